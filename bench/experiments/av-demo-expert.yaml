# Issue-41 ablation of the demos' expert: the MPC with the episode's realized demand (the
# paper's MPC, the default) against the same MPC planning on the expected rates, whose
# decisions the state can explain. mpc-oracle keeps the realized demand in both.
name: av-demo-expert
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to demos of
  the expert MPC planning on the realized demand (the paper's) or on the expected rates;
  mpc-oracle plans on the realized demand in both; bilevel-original uses no demos.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  av.demo_expert: [realized, expected]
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
