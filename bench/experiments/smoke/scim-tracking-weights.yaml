# Ablation of the SCIM tracking weights: the paper estimates the FOP's weights on the subgoal
# deviations by inverse optimization; here they are fixed (rho_store = rho_order = 0.2, the
# default) and this compares a five times stronger tracking of the store positions (1.0).
name: scim-tracking-weights
description: >
  Two warehouses supply six stores with seasonal demand. The FOP tracks the upper level's
  store positions with the weight rho_store = 0.2 (the default, as rho_order) or 1.0;
  bilevel-original and bilevel-learned at each, the LP MPC oracle as the reference.
profile: smoke
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  seed: [0]
  scim.rho_store: [0.2, 1.0]
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
