"""Errors the rig reports to its user as one line.

The command line maps `UsageError` to exit 2 (bad input, nothing moved) and `RunFailed`
to exit 1 (the run started and ended in a safe state without completing).
"""


class RigError(Exception):
    """An error whose message is a complete sentence for the person at the rig."""


class UsageError(RigError):
    """Bad input: a config key, an option value, a protocol out of bounds. Nothing has moved."""


class RunFailed(RigError):
    """The run started but could not complete; outputs are safe and the run file says why."""


class Aborted(RigError):
    """The operator stopped the run (Ctrl-C, SIGTERM, or the abort control)."""
