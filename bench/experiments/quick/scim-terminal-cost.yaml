# The paper's terminal-cost baselines that act alone, on SCIM: a quadratic terminal cost of
# the store positions after shipping and the orders, fitted to the expert's cost-to-go
# (value-approx) or identified from its decisions by inverse KKT (inverse-mpc, the Inverse
# MPC row of the paper's SCIM table).
name: scim-terminal-cost
description: >
  SCIM (2w6s). value-approx and inverse-mpc act alone: the one-step FOP without its subgoal
  plus a quadratic terminal cost of the state after the decision; the expert MPC is the
  oracle.
profile: quick
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  value-approx: {}
  inverse-mpc: {}
grid:
  seed: [0, 1, 2, 3, 4]
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
