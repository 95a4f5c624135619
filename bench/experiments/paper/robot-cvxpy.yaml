# The ReLU terms learned by gradient through a cvxpylayers layer against inverse optimization.
name: robot-cvxpy
profile: paper
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  bilevel-cvxpy: {demo_sampling: spread}
  bilevel-learned: {demo_sampling: spread}
  e2e-rl: {}
grid:
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
reference: cvxpy_layers.robot
report:
  table: [travel_time_s, path_length_m, energy_j, success]
  oracle: mpc-oracle
  compare: {method: bilevel-learned, metrics: [travel_time_s, success]}
