# SCIM on the public one-factory presets (1f2s, 1f3s, 1f10s: the instances of the public
# A2C-GNN supply-chain code), run as the public simulator runs them (dynamics: public, its
# 31-step loop; reports/reference/scim-public shows the rule's rewards match it), one table
# per preset and a summary by preset. Beyond the paper, whose SCIM table is scim-main.
# no-order (never produce, never ship) is the floor, as no-rebalancing is on AV: with no
# stock at the start it sells nothing and pays the backlog penalty as it grows (about
# -102,000 on 1f2s), the level where the quick run's collapsed trainings sat (training
# rewards -40,000 to -108,000 on 1f2s seeds 3 and 4).
name: scim-presets
description: >
  The public one-factory presets: the expert MPC (the oracle), the bi-level framework with
  the original and the learned lower level, end-to-end RL, the S-type rule at its own
  grid-searched levels (s-type) and at the public levels (s-type-public), and never
  ordering (no-order, the floor); does the ordering of the 2w6s main table hold?
tasks:
  scim: {dynamics: public}
methods:
  mpc-oracle: {}
  bilevel-original: {}
  bilevel-learned: {}
  e2e-rl: {}
  s-type: {}
  s-type-public: {}
  no-order: {}
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
  gap_closed:
    oracle: mpc-oracle
    original: bilevel-original
    learned: bilevel-learned
    metric: reward
  pivot:
    rows: instance
    metric: reward
    gap_closed: true
profiles:
  smoke:
    grid:
      seed: [0]
      scim.instance: [1f2s]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
      scim.instance: [1f2s, 1f3s, 1f10s]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      scim.instance: [1f2s, 1f3s, 1f10s]
