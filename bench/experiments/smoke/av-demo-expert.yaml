# Issue-41 ablation of the demos' expert: the MPC with the episode's realized demand (the
# paper's MPC, the default) against the same MPC planning on the expected rates, whose
# decisions the state can explain. mpc-oracle keeps the realized demand in both.
name: av-demo-expert
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to demos of the
  expert MPC planning on the realized demand (the paper's) or on the expected rates;
  mpc-oracle plans on the realized demand in both; bilevel-original uses no demos.
profile: smoke
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  seed: [0]
  av.demo_expert: [realized, expected]
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
