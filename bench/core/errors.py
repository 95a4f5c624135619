"""The harness's errors that the CLI turns into exit codes, in a module that imports
nothing, so that ``bench --help`` and ``bench list`` need neither pandas nor Ray."""


class LockedError(RuntimeError):
    """Another process is writing this experiment."""


class ClusterUnreachableError(RuntimeError):
    """A Ray cluster address where nothing accepts a connection."""
