# Ablation of the robot demos: the paper fits the raw expert demos; mirrored images of each
# demo step in the start-goal line (demo_symmetries) are a departure this project used.
name: robot-demo-mirror
description: >
  A unicycle drives 3.5 m to a goal between three obstacles. bilevel-learned fits its
  ReLU terms to the raw expert demos (the paper's) or to the demos plus their mirror
  images in the start-goal line; bilevel-original (no terms) and the NMPC oracle are the
  references.
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {demo_sampling: spread}
  bilevel-original: {}
grid:
  bilevel-learned.demo_symmetries: [false, true]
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
    methods:
      bilevel-learned: {hidden: 128}
      bilevel-original: {hidden: 128}
    grid:
      seed: [0, 1, 2, 3, 4]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
