# How close each lower level's rebalancing flows are to the expert's at the same states.
name: av-distance
description: >
  Cosine similarity and Manhattan distance, per step, between the rebalancing flows of
  the bi-level methods and the flows MPC would choose from the same state.
profile: quick
tasks:
  av: {distance_to_expert: true}
methods:
  bilevel-original: {}
  bilevel-learned: {}
grid:
  seed: [0, 1, 2, 3, 4]
reference: av_distance_to_mpc
report:
  table: [cosine_similarity, manhattan_distance, reward]
