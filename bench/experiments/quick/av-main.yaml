# The paper's AV table: MPC (oracle) against the bi-level framework with the original and
# the learned lower level, and end-to-end RL, on the seeded synthetic city.
name: av-main
description: >
  AV rebalancing on a 3 x 4 synthetic city with a west-to-east peak-hour commute.
  mpc-oracle plans 10 steps ahead with the true demand; bilevel-original and
  bilevel-learned train an A2C-GNN over the one-step FOP, without and with ReLU terms
  learned by inverse optimization from expert demos; e2e-rl outputs the flows directly.
profile: quick
tasks:
  av: {}
methods:
  mpc-oracle: {}
  no-rebalancing: {}
  # 20 demos and the alternating heuristic (2 restarts): the paper's 100 demos and exact MIP
  # do not fit the quick budget (av-n-demos and av-inverse-solver measure both)
  bilevel-learned: {}
  bilevel-original: {}
  inverse-mpc: {}
  e2e-rl: {}
grid:
  seed: [0, 1, 2, 3, 4]
reference: main_av
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
