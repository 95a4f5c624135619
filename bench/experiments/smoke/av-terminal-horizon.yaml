# The terminal-cost controllers' horizon N on AV: the paper's baselines are one-step (N = 1,
# the FOP plus a terminal cost, the default); N = 3 plans over three steps of the expert
# MPC's model with the expected demand (tasks/av/horizon.py) before the same terminal cost.
name: av-terminal-horizon
description: >
  AV rebalancing on the synthetic city. value-approx and inverse-mpc act alone with
  horizon 1 (the one-step FOP) and 3 (three steps of the MPC's model, the demand beyond
  the step now its expectation), each plus its quadratic terminal cost on the state after
  the last step; the expert MPC (horizon 10, the true demand) is the oracle.
profile: smoke
tasks:
  av: {}
methods:
  mpc-oracle: {}
  value-approx: {}
  inverse-mpc: {}
grid:
  seed: [0]
  value-approx.horizon: [1, 3]
  inverse-mpc.horizon: [1, 3]
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
