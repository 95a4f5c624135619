# The ReLU terms learned by gradient through a cvxpylayers layer against inverse optimization.
name: av-cvxpy
profile: paper
tasks:
  av: {}
methods:
  mpc-oracle: {}
  no-rebalancing: {}
  bilevel-cvxpy: {}
  bilevel-learned: {}
grid:
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
reference: cvxpy_layers.av
report:
  table: [reward, served_demand]
