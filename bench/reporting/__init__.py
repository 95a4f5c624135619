"""Reports from data: collected runs, statistics, tables, figures' data, the paper's
printed numbers and the paper index.
"""

SHAPES_RESULTS = False
"""A package's index: its modules are keyed each on its own, this file holds nothing."""
