# AV on the ten public cities (MIT-licensed AMoD scenario files, not shipped: put them in
# $AMOD_DATA or ~/.cache/hierbench/amod), each with its published calibration (demand ratio,
# start hour, minutes per step, cost per vehicle-minute; tasks/av/cities.yaml).
name: av-cities
description: >
  AV rebalancing on the public AMoD cities at their calibrations: the expert MPC (the
  oracle), serving without rebalancing, the bi-level framework with the original and the
  learned lower level, and end-to-end RL; one table per city and a summary by city.
tasks:
  av: {}
methods:
  mpc-oracle: {}
  no-rebalancing: {}
  bilevel-original: {}
  bilevel-learned: {}
  e2e-rl: {}
report:
  table: [reward, served_demand]
  oracle: mpc-oracle
  gap_closed:
    oracle: mpc-oracle
    original: bilevel-original
    learned: bilevel-learned
    metric: reward
  pivot:
    rows: scenario
    metric: reward
    describe: {regions: scenario.n, fleet: scenario.fleet}
    gap_closed: true
profiles:
  smoke:
    grid:
      seed: [0]
      av.scenario: [nyc_brooklyn, porto]
  quick:
    grid:
      seed: [0, 1, 2, 3, 4]
      av.scenario: [nyc_brooklyn, nyc_man_north, nyc_man_middle, nyc_man_south,
                    san_francisco, porto, rome, shenzhen_downtown_west,
                    shenzhen_downtown_east, shenzhen_north]
  paper:
    grid:
      seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
      av.scenario: [nyc_brooklyn, nyc_man_north, nyc_man_middle, nyc_man_south,
                    san_francisco, porto, rome, shenzhen_downtown_west,
                    shenzhen_downtown_east, shenzhen_north]
