# The ReLU terms learned by gradient through a cvxpylayers layer against inverse
# optimization, on the SCIM task.
name: scim-cvxpy
profile: quick
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  bilevel-cvxpy: {}
  bilevel-learned: {}
grid:
  seed: [0, 1, 2, 3, 4]
reference: cvxpy_layers.scim
report:
  table: [reward, served_demand]
