# Ablation of the SCIM store shelf cost: 0.5 a unit and step (1/12 of the price, inside the
# public one-factory presets' range of 1/15 to 2/15; the default) against 1.0, which an
# earlier version of this project used so that static order-up-to levels fall behind.
name: scim-shelf-cost
description: >
  Two warehouses supply six stores with seasonal demand, with a store's shelf costing
  0.5 (the default) or 1.0 a unit and step. The LP MPC oracle, the bi-level methods and
  the S-type order-up-to heuristic at each cost.
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
  s-type: {}
grid:
  scim.store_storage_cost: [null, 1.0]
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
