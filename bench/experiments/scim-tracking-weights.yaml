# Ablation of the SCIM tracking weights: the paper estimates the weights rho of the FOP's
# subgoal violations by inverse optimization (tracking_weights: learned, the default);
# fixed keeps them at the prior (the unit price under the L1 penalty).
name: scim-tracking-weights
description: >
  Two warehouses supply six stores with seasonal demand. bilevel-learned fits its ReLU
  terms with the tracking weights rho estimated beside them (learned) or held at the
  prior (fixed); bilevel-original uses the prior either way; the LP MPC oracle is the
  reference.
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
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
