"""The controller's error and a helper its modules share."""

from __future__ import annotations

from typing import Any


class ControllerError(ValueError):
    """A policy file or an observation that cannot be used, with what is wrong and where."""


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)
