# Ablation of the AV subgoal: the paper's desired distribution of the whole idle fleet
# (subgoal_share 1.0, the default) against a lower bound on half of it (0.5), which an
# earlier version of this project used.
name: av-subgoal-share
description: >
  AV rebalancing on the synthetic city with the subgoal placing the whole idle fleet
  (the paper's, kappa = 1) or half of it (kappa = 0.5, the rest placed by the lower
  level). mpc-oracle does not use the subgoal; bilevel-original and bilevel-learned
  train an A2C-GNN over the one-step FOP at each kappa.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  av.subgoal_share: [1.0, 0.5]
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
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
