# Ablation of the robot expert's control weight: the NMPC pays the reward's c_u on ||u||^2
# (the default: the paper's rewards mirror the MPC stage costs) or 0.01 whatever c_u, which
# an earlier version of this project used.
name: robot-expert-weights
description: >
  A unicycle drives 3.5 m to a goal between three obstacles. The NMPC expert
  (mpc-oracle, and the source of bilevel-learned's demos) weighs ||u||^2 by the reward's
  c_u = 0.05 or by 0.01. bilevel-original uses no expert: its numbers are those of
  robot-main.
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {demo_sampling: spread}
grid:
  robot.expert_r: [null, 0.01]
report:
  table: [travel_time_s, path_length_m, energy_j, reward, success, collisions]
  oracle: mpc-oracle
  compare:
    method: bilevel-learned
    metrics: [travel_time_s, reward, success]
profiles:
  smoke:
    grid:
      seed: [0]
  quick:
    methods:
      bilevel-learned: {hidden: 128}
    grid:
      seed: [0, 1, 2, 3, 4]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
