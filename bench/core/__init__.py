"""The plug-in API and what every stage key holds: the Task/Method API, parameters, task
contracts, the plug-in registry, the pinned kernels, distances, errors.
"""

SHAPES_RESULTS = False
"""A package's index: its modules are keyed each on its own, this file holds nothing."""
