# The robot under a non-convex true cost: a Gaussian repulsive field around each obstacle.
name: robot-nonconvex
profile: smoke
tasks:
  robot: {nonconvex: true}
methods:
  mpc-oracle: {}
  bilevel-learned: {demo_sampling: spread}
  bilevel-original: {}
  e2e-rl: {}
grid:
  seed: [0]
reference: robot_nonconvex_cost
report:
  table: [travel_time_s, path_length_m, energy_j, success, collisions]
  oracle: mpc-oracle
  compare: {method: bilevel-learned, metrics: [travel_time_s, success]}
