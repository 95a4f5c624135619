"""Running an experiment: the plan of stages, estimates, the stage runner, the executors,
tuning, the paper command.
"""

SHAPES_RESULTS = False
"""A package's index: its modules are keyed each on its own, this file holds nothing."""
