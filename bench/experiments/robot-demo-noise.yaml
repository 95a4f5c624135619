# The paper's sensitivity to noise in the demos (appendix "Sensitivity Analysis", figure
# noise): the FOP fitted to demos whose actions carry Gaussian noise relative to their scale
# (projected back to feasibility), judged without training by its distance to the
# noise-free expert's decisions on the expert's own evaluation episodes.
name: robot-demo-noise
description: >
  Robot navigation on the training layouts. bilevel-learned fits its ReLU terms to demos
  with relative noise demo_noise on the expert's actions and is evaluated held out
  against the noise-free expert; bilevel-original is the FOP without terms.
tasks:
  robot: {}
methods:
  bilevel-original: {evaluation: held-out}
  bilevel-learned: {evaluation: held-out, demo_sampling: spread}
report:
  table: [heldout_cosine_similarity, heldout_manhattan_distance, heldout_relative_l1]
  figures:
    - {x: bilevel-learned.demo_noise, y: heldout_cosine_similarity}
    - {x: bilevel-learned.demo_noise, y: heldout_manhattan_distance}
profiles:
  smoke:
    grid:
      seed: [0]
      bilevel-learned.demo_noise: [0.0, 0.2]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
      bilevel-learned.demo_noise: [0.0, 0.05, 0.1, 0.2, 0.3]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      bilevel-learned.demo_noise: [0.0, 0.05, 0.1, 0.2, 0.3]
