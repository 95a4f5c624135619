"""The results store: stage artifacts, the data tables, verification and pruning."""

SHAPES_RESULTS = False
"""A package's index: its modules are keyed each on its own, this file holds nothing."""
