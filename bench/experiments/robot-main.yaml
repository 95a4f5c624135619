# The paper's robot table: NMPC (oracle) against the bi-level framework with the original
# and the learned lower level, and end-to-end SAC, on the fixed obstacle layout.
name: robot-main
description: >
  A unicycle drives 3.5 m to a goal between three obstacles. mpc-oracle is a nonlinear
  MPC (CasADi + IPOPT); the bi-level methods train SAC to propose waypoints for the
  one-step QP, without and with ReLU terms learned from expert demos (on randomized
  layouts; evaluation on the fixed one); e2e-rl is SAC on (v, w).
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {demo_sampling: spread}
  bilevel-original: {}
  inverse-mpc: {demo_sampling: spread}
  e2e-rl: {}
reference: main_robot
report:
  table: [travel_time_s, path_length_m, energy_j, success, collisions]
  oracle: mpc-oracle
  compare:
    method: bilevel-learned
    metrics: [travel_time_s, success]
profiles:
  smoke:
    grid:
      seed: [0]
  quick:
    # SAC at 128 hidden units (the paper: 256): an update costs a third, so the quick
    # budget (200 episodes, batch 128) fits in the time
    methods:
      bilevel-learned: {hidden: 128}
      bilevel-original: {hidden: 128}
      e2e-rl: {hidden: 128}
    grid:
      seed: [0, 1, 2, 3, 4]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
