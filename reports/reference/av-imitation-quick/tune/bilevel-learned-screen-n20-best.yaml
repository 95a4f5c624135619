method: bilevel-learned
metric: reward
direction: maximize
value: 8051.1530425092305
params:
  screen: 1
trials: 2
seeds:
- 1000
- 1001
