"""The one exception type for a user's mistake: the CLI prints it as `error: ...` and exits 2."""


class SpillHlsError(Exception):
    """Bad input from the user (argument, file, configuration); never a bug in spill-hls."""


class ConfigMismatchError(SpillHlsError, ValueError):
    """A model-based controller met spills of another SpillConfig than it was built for."""
