# The paper's terminal-cost baselines that act alone, on the robot: a quadratic terminal cost
# of the pose relative to the goal, fitted to the expert's cost-to-go (value-approx) or
# identified from its decisions by inverse KKT (inverse-mpc; the paper's robot table marks
# its Inverse MPC `*`, colliding). Each acts through IPOPT over the exact unicycle with the
# obstacles hard (controller: task, the issue's) or through the FOP's linearized QP (fop).
name: robot-terminal-cost
description: >
  The unicycle on the fixed layout (demos from the randomized training layouts).
  value-approx and inverse-mpc act alone: the FOP's effort cost plus a quadratic
  terminal cost of the next pose relative to the goal, solved by IPOPT with the obstacle
  discs (controller task) or as the FOP's QP with its half-planes (fop); the expert NMPC
  is the reference.
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  value-approx: {}
  inverse-mpc: {}
grid:
  value-approx.controller: [task, fop]
  inverse-mpc.controller: [task, fop]
report:
  table: [travel_time_s, path_length_m, energy_j, success, collisions]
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
