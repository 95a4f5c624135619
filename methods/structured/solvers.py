"""Settings shared by every Clarabel solve of the structured and terminal-cost methods.

Clarabel's default linear algebra (faer) runs on as many threads as the machine has cores,
and on the larger KKT systems (the alternating theta step at 100 AV demos) the last digits
of its solution depend on that count, which the alternating descent then amplifies. One
thread makes a stage's numbers the same on any machine; it is also faster where the harness
already runs one stage per core (a 100-demo theta step: 3.3 s against 5.5 s with two).
"""

CLARABEL_THREADS = 1
CLARABEL = {"solver": "CLARABEL", "max_threads": CLARABEL_THREADS}
"""Keyword arguments of ``cvxpy.Problem.solve`` for a Clarabel solve."""
