# How close each lower level's rebalancing flows are to the expert's at the same states.
name: av-distance
description: >
  Cosine similarity and Manhattan distance, per step, between the rebalancing flows of
  the bi-level methods and the flows MPC would choose from the same state.
tasks:
  av: {distance_to_expert: true}
methods:
  bilevel-original: {}
  bilevel-learned: {}
reference: av_distance_to_mpc
report:
  table: [cosine_similarity, manhattan_distance, reward]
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
