# The robot under a non-convex true cost: a Gaussian repulsive field around each obstacle.
name: robot-nonconvex
tasks:
  robot: {nonconvex: true}
methods:
  mpc-oracle: {}
  bilevel-learned: {demo_sampling: spread}
  bilevel-original: {}
  e2e-rl: {}
reference: robot_nonconvex_cost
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
