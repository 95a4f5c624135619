# Data efficiency: supervised imitation of the expert (kNN, random forest, MLP) from N expert
# decisions against the learned lower level, as in the paper's appendix "Data efficiency"
# (it reports AV with N = 100, 500, 2000 for imitation and N = 100 for its method).
name: av-imitation
description: >
  AV rebalancing on the synthetic city. imitation regresses the subgoal the expert's
  action attains from the state's features and decodes it through the original FOP, for
  each model and each number of expert decisions N; bilevel-learned fits its ReLU terms
  to N = 20 or 100 decisions; the expert MPC is the reference.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  no-rebalancing: {}
  imitation: {}
  bilevel-learned: {}
grid:
  imitation.model: [knn, forest, mlp]
reference: av_data_efficiency
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
  pivot: {rows: n_demos, metric: reward}
profiles:
  smoke:
    grid:
      seed: [0]
      imitation.n_demos: [10, 20]
      bilevel-learned.n_demos: [10, 20]
  quick:
    methods:
      # the descents stop at a 1e-3 relative decrease, not the profile's 1e-4: on the tuning
      # seeds 1000, 1001 (bench tune, reports/reference/av-imitation-quick/tune/) the reward was
      # 8026 against 8028 at N = 20 and 8011 against 7844 at N = 100, with 21-33% less fit time
      # the second study there kept restarts at 2: without the hops the N = 100 fits took 46%
      # less time but gave 7742 against 8011; the third left the starts unscreened (screen 0):
      # continuing only the start that leads after 1 or 3 steps gave 7797 against 8011 at N = 100
      bilevel-learned: {fit_tol: 0.001}
    grid:
      seed: [0, 1, 2, 3, 4]
      imitation.n_demos: [100, 500, 2000]
      bilevel-learned.n_demos: [20, 100]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      imitation.n_demos: [100, 500, 2000]
      bilevel-learned.n_demos: [20, 100]
