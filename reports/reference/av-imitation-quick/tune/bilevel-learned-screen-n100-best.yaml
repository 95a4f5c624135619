method: bilevel-learned
metric: reward
direction: maximize
value: 7797.190627055592
params:
  screen: 3
trials: 2
seeds:
- 1000
- 1001
