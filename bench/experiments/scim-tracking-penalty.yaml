# Ablation of the SCIM tracking penalty: the paper prices a subgoal violation eps as
# rho |eps| (l1, the default); squared prices rho eps^2 (the earlier FOP here, a QP whose
# solution moves smoothly with the subgoal), each with learned and with fixed weights.
name: scim-tracking-penalty
description: >
  Two warehouses supply six stores with seasonal demand. The FOP tracks the upper
  level's subgoal with the L1 or the squared penalty, its weights learned with the ReLU
  terms or fixed at the prior (the price under l1, 0.2 under squared); bilevel-original
  and bilevel-learned at each, the LP MPC oracle as the reference.
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  scim.tracking: [l1, squared]
  scim.tracking_weights: [learned, fixed]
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
