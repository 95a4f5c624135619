# Issue-41 ablation of what the AV subgoal places: the paper's program (eq:reb), where the
# FOP chooses trips and moves against the idle distribution after both (joint, the default),
# against the public AMoD code's order (matched: trips by the matching LP first, then moves
# that place the idle vehicles left) and the same counting the next step's arrivals
# (available).
name: av-subgoal-form
description: >
  AV rebalancing on the synthetic city with the subgoal on the idle distribution after
  trips and moves (joint, the paper's), on the idle vehicles the matching LP's trips
  leave (matched, the public AMoD code's) or on those plus the next step's arrivals
  (available). bilevel-original and bilevel-learned train an A2C-GNN over the one-step
  FOP of each form.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  bilevel-learned: {}
  bilevel-original: {}
grid:
  av.subgoal_form: [joint, matched, available]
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
  # the paper's Inv-Bi-level: 100 expert decisions, the inverse problem solved exactly
  paper:
    methods:
      bilevel-learned: {n_demos: 100, solver: scip}
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
