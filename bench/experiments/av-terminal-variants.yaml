# The terminal-cost controllers beyond the paper's on AV. Horizon: the paper's baselines are
# one-step (N = 1, the FOP plus a terminal cost, the default); N = 3 plans over three steps
# of the expert MPC's model with the expected demand (tasks/av/horizon.py) before the same
# terminal cost. Stage cost: the paper's inverse MPC learns the quadratic terminal cost
# (none, the default); diagonal fits a stage cost u'diag(R)u with it (Zhang et al.'s).
name: av-terminal-variants
description: >
  AV rebalancing on the synthetic city. value-approx and inverse-mpc act alone with
  horizon 1 (the one-step FOP) and 3 (three steps of the MPC's model, the demand beyond
  the step now its expectation), each plus its quadratic terminal cost on the state
  after the last step; inverse-mpc also with a fitted diagonal stage cost; the expert
  MPC (horizon 10, the true demand) is the oracle.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  value-approx: {}
  inverse-mpc: {}
grid:
  value-approx.horizon: [1, 3]
  inverse-mpc.horizon: [1, 3]
  inverse-mpc.stage_cost: [none, diagonal]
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
