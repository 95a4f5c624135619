# Issue-41 ablation of where the demos come from: the first n_demos expert steps (one
# stretch of one episode, the default) against n_demos spread evenly over the demo episodes,
# as the paper asks ("T_e is chosen to cover diverse operating conditions").
name: av-demo-sampling
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to the first
  n_demos expert steps or to n_demos spread over the expert's demo episodes;
  bilevel-original and the MPC oracle are the references.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  bilevel-learned.demo_sampling: [first, spread]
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
