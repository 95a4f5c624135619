method: bilevel-learned
metric: reward
direction: maximize
value: 8010.632696776897
params:
  restarts: 2
trials: 2
seeds:
- 1000
- 1001
