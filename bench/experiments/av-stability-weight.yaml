# Issue-41 ablation of the stability weight: bilevel-learned's FOP has l = 0.01, the
# original's l = 0; bilevel-original at l = 0.01 separates the ReLU terms' effect from l's.
name: av-stability-weight
description: >
  AV rebalancing on the synthetic city. bilevel-original trains over the FOP with the
  stability weight l = 0 (the default) or l = 0.01 (bilevel-learned's); bilevel-learned
  and the MPC oracle are the references.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  bilevel-original.l: [0.0, 0.01]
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
