# Issue-41 ablation of the RL budget: av-main's two bi-level rows with the paper's A2C
# budget (10000 episodes, Adam 5e-5) where quick trains 1000 episodes at 1e-3. Here: 4 episodes at the paper's learning rate (a check that the override runs).
name: av-rl-budget
description: >
  AV rebalancing on the synthetic city. bilevel-original and bilevel-learned train the
  A2C-GNN over the one-step FOP for the paper's 10000 episodes at Adam 5e-5; the MPC oracle
  is the reference.
profile: smoke
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  seed: [0]
budget: {episodes: 4, lr: 5.0e-5}
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
