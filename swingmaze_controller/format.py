"""What every reader of an export shares: the format's name and version, and the error."""

FORMAT = "swingmaze-policy"
VERSION = 1


class ControllerError(ValueError):
    """A policy file or an observation that cannot be used, with what is wrong and where."""
