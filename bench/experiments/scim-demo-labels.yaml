# Ablation of the SCIM demo labels: the demos' order subgoal is the orders the expert placed
# (attained, the paper's and the default) or the upper level's neutral one (z = 0, the
# expected demand), which leaves the fit free to lower the order weights instead.
name: scim-demo-labels
description: >
  Two warehouses supply six stores with seasonal demand. bilevel-learned fits its ReLU
  terms to demos labelled with the expert's own orders (the paper's) or with the neutral
  order subgoal; bilevel-original and the LP MPC oracle are the references at each
  labelling.
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  scim.demo_orders: [attained, neutral]
report:
  table: [reward, served_demand]
  gap_closed:
    oracle: mpc-oracle
    original: bilevel-original
    learned: bilevel-learned
    metric: reward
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
