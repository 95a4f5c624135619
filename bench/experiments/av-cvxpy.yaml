# The ReLU terms learned by gradient through a cvxpylayers layer against inverse optimization.
name: av-cvxpy
tasks:
  av: {}
methods:
  mpc-oracle: {}
  no-rebalancing: {}
  bilevel-cvxpy: {}
  bilevel-learned: {}
reference: cvxpy_layers.av
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
  compare:
    method: bilevel-learned
    metrics: [reward, served_demand]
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
