# The harness's reference grid on the minimal LQR task: the Riccati oracle against a
# behaviour-cloned linear policy (clean and noisy demos) and basic random search.
name: lqr-main
description: >
  Linear-quadratic regulation of a random open-loop-unstable system (4 states, 2
  inputs). The expert is the Riccati-optimal gain; regret is a method's cost minus the
  oracle's on the same noise. linear-bc fits an affine policy to expert demos with
  Gaussian noise on the actions (the demo_noise axis); random-search trains with the
  profile's budget.
tasks:
  lqr: {n: 4, m: 2, steps: 30, noise: 0.1}
methods:
  mpc-oracle: {}
  linear-bc: {n_demos: 2}
  random-search: {}
grid:
  demo_noise: [0.0, 0.1, 0.3]
report:
  table: [reward, regret, final_state_norm]
profiles:
  smoke:
    grid:
      seed: [0, 1, 2]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
