"""The one exception vibro raises for bad input: a one-line, user-facing message."""


class VibroError(ValueError):
    """Bad input or a failed run, described in one line that names the field."""
