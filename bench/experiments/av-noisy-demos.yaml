# The paper's claim on noisy demos (appendix "Sensitivity to Data Noise"): the bi-level
# framework whose lower level is learned from noisy demos improves on the noisy
# demonstrator itself (by 1.7% in reward, noise level not printed). Both get the same
# relative noise on the expert's actions at each grid point.
name: av-noisy-demos
description: >
  AV rebalancing on the synthetic city. noisy-expert acts with the expert's decisions
  plus Gaussian noise relative to their scale (projected back to feasibility);
  bilevel-learned fits its ReLU terms to demos with the same noise and trains the
  A2C-GNN over them; the noise-free expert is the oracle.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  noisy-expert: {}
  bilevel-learned: {}
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
  compare:
    method: bilevel-learned
    metrics: [reward]
profiles:
  smoke:
    grid:
      seed: [0]
      demo_noise: [0.2]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
      demo_noise: [0.1, 0.2, 0.3]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      demo_noise: [0.1, 0.2, 0.3]
