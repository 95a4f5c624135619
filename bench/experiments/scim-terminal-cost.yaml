# The paper's terminal-cost baselines that act alone, on SCIM: a quadratic terminal cost of
# the store positions after shipping and the orders, fitted to the expert's cost-to-go
# (value-approx) or identified from its decisions by inverse KKT (inverse-mpc, the Inverse
# MPC row of the paper's SCIM table).
name: scim-terminal-cost
description: >
  SCIM (2w6s). value-approx and inverse-mpc act alone: the one-step FOP without its
  subgoal plus a quadratic terminal cost of the state after the decision; the expert MPC
  is the oracle.
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  value-approx: {}
  inverse-mpc: {}
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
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
