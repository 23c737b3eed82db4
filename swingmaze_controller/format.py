"""What every reader of an export shares: the format's name and version, and the error."""

from swingmaze_controller.errors import ControllerError  # noqa: F401 - one error for all readers

FORMAT = "swingmaze-policy"
VERSION = 1
