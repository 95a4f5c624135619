# Issue-41 ablation of the RL budget: av-main's two bi-level rows with the paper's A2C
# budget (10000 episodes, Adam 5e-5) where quick trains 1000 episodes at 1e-3.
name: av-rl-budget
description: >
  AV rebalancing on the synthetic city. bilevel-original and bilevel-learned train the
  A2C-GNN over the one-step FOP for the paper's 10000 episodes at Adam 5e-5; the MPC
  oracle is the reference.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
report:
  table: [reward, served_demand]
  gap_closed:
    oracle: mpc-oracle
    original: bilevel-original
    learned: bilevel-learned
    metric: reward
profiles:
  # 4 episodes at the paper's learning rate (a check that the override runs)
  smoke:
    grid:
      seed: [0]
    budget: {episodes: 4, lr: 5.0e-05}
  # the paper's A2C budget in the quick profile (its demos, fits and evaluation)
  quick:
    grid:
      seed: [0, 1, 2]
    budget: {episodes: 10000, lr: 5.0e-05}
  # the paper profile's budget is the paper's own: av-main's bi-level rows.
  # The paper's Inv-Bi-level: 100 expert decisions, the inverse problem solved exactly
  paper:
    methods:
      bilevel-learned: {n_demos: 100, solver: scip}
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
