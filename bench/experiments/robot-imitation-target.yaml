# What imitation regresses on the robot: the subgoal the expert's action attains, decoded by
# the original FOP (the default), or the action itself, projected onto the bounds. The
# original FOP tracks a one-step subgoal softly against its effort cost: at the expert's own
# next pose it drives at Ts^2 c_p / (Ts^2 c_p + c_u + l) = 1/7 of the expert's speed, so a
# perfect regressor of that subgoal still crawls; the action target has no decoding step.
name: robot-imitation-target
description: >
  The unicycle on the fixed layout (demos from the randomized training layouts).
  imitation (random forest and kNN) regresses the subgoal the expert's action attains
  and decodes it through the original FOP, or regresses the expert's (v, w) and clips it
  to the bounds; the expert MPC is the reference.
tasks:
  robot: {}
methods:
  mpc-oracle: {}
  imitation: {}
report:
  table: [travel_time_s, path_length_m, energy_j, success, collisions]
  oracle: mpc-oracle
profiles:
  smoke:
    grid:
      seed: [0]
      imitation.model: [knn, forest]
      imitation.n_demos: [10, 20]
      imitation.target: [subgoal, action]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
      imitation.model: [knn, forest]
      imitation.n_demos: [100, 500, 2000]
      imitation.target: [subgoal, action]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      imitation.model: [knn, forest]
      imitation.n_demos: [100, 500, 2000]
      imitation.target: [subgoal, action]
