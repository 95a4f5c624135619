# Issue-41 ablation of the episode length: the paper trains with "a maximum of 50 decision
# steps per episode"; the synthetic city runs 20. Its demand profile spans the episode (the
# commute peak at mid-episode), so 50 steps is the same day at a longer peak period.
name: av-episode-length
description: >
  AV rebalancing on the synthetic city with episodes of 20 steps (the default) or 50
  (the paper's maximum); mpc-oracle, bilevel-original and bilevel-learned at each
  length.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  av.steps: [20, 50]
report:
  table: [reward, served_demand]
  gap_closed:
    oracle: mpc-oracle
    original: bilevel-original
    learned: bilevel-learned
    metric: reward
profiles:
  smoke:
    grid:
      seed: [0]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
  # the paper's Inv-Bi-level: 100 expert decisions, the inverse problem solved exactly
  paper:
    methods:
      bilevel-learned: {n_demos: 100, solver: scip}
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
