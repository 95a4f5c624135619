# Ablation of the SCIM demo labels: the demos' order subgoal is the neutral one (z = 0, the
# expected demand; the default) or the orders the expert placed (attained), which pins the
# orders and leaves the ReLU terms only the production cost to cancel.
name: scim-demo-labels
description: >
  Two warehouses supply six stores with seasonal demand. bilevel-learned fits its ReLU terms
  to demos labelled with the neutral order subgoal or with the expert's own orders;
  bilevel-original and the LP MPC oracle are the references at each labelling.
profile: paper
tasks:
  scim: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  scim.demo_orders: [neutral, attained]
report:
  table: [reward, served_demand]
  gap_closed: {oracle: mpc-oracle, original: bilevel-original, learned: bilevel-learned,
               metric: reward}
