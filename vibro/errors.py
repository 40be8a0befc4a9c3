"""The one exception vibro raises for bad input, and its warning: one-line, user-facing messages."""


class VibroError(ValueError):
    """Bad input or a failed run, described in one line that names the field."""


class VibroWarning(UserWarning):
    """A legal input whose result a user should doubt (a MuJoCo step far above the system's)."""
