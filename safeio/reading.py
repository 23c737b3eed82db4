"""Reading a YAML file someone else wrote: capped in size, parsed by `yaml.safe_load` (data
only, never objects), every failure an `InputError` naming the file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from safeio.errors import InputError


def read_yaml(path: Path, max_bytes: int, corrupt: str = "corrupt") -> Any:
    """The document in `path`; over `max_bytes`, unreadable or not YAML: an InputError
    `<path>: <corrupt> (<why>)`."""
    try:
        if path.stat().st_size > max_bytes:
            raise InputError(f"{path}: {corrupt} (over {max_bytes} bytes)")
        return yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        # ValueError: an integer of over 4300 digits; RecursionError: nesting thousands deep
        raise InputError(f"{path}: {corrupt} ({exc.__class__.__name__})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
