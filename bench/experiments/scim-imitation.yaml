# Data efficiency: supervised imitation of the expert (kNN, random forest, MLP) from N expert
# decisions against the learned lower level, as in the paper's appendix "Data efficiency"
# (it reports AV with N = 100, 500, 2000 for imitation and N = 100 for its method).
name: scim-imitation
description: >
  Two warehouses supplying six stores (2w6s). imitation regresses the subgoal the
  expert's action attains from the state's features and decodes it through the original
  FOP, for each model and each number of expert decisions N; bilevel-learned fits its
  ReLU terms to N = 20 or 100 decisions; the expert MPC is the reference.
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  imitation: {}
  bilevel-learned: {}
grid:
  imitation.model: [knn, forest, mlp]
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
    grid:
      seed: [0, 1, 2, 3, 4]
      imitation.n_demos: [100, 500, 2000]
      bilevel-learned.n_demos: [20, 100]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      imitation.n_demos: [100, 500, 2000]
      bilevel-learned.n_demos: [20, 100]
