# The paper's SCIM table: LP MPC (oracle) against the bi-level framework with the original
# and the learned lower level, end-to-end RL and the S-type (order-up-to) heuristic.
name: scim-main
description: >
  Two warehouses with tight production limits supply six stores with seasonal demand.
  mpc-oracle plans 10 steps ahead with the true demand; bilevel-original and
  bilevel-learned train an A2C-GNN (Dirichlet over store inventories, Gaussian orders)
  over the one-step FOP, without and with ReLU terms learned by inverse optimization
  from expert demos; e2e-rl outputs shipments and orders directly; s-type uses
  order-up-to levels tuned on training episodes.
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
  inverse-mpc: {}
  e2e-rl: {}
  s-type: {}
reference: main_scim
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
