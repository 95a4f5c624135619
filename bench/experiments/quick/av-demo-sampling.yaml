# Issue-41 ablation of where the demos come from: the first n_demos expert steps (one
# stretch of one episode, the default) against n_demos spread evenly over the demo episodes,
# as the paper asks ("T_e is chosen to cover diverse operating conditions").
name: av-demo-sampling
description: >
  AV rebalancing on the synthetic city. bilevel-learned fits its ReLU terms to the first
  n_demos expert steps or to n_demos spread over the expert's demo episodes;
  bilevel-original and the MPC oracle are the references.
profile: quick
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  seed: [0, 1, 2, 3, 4]
  bilevel-learned.demo_sampling: [first, spread]
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
