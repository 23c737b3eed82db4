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
    kind = file_kind(path)
    if kind not in (None, "missing"):  # a FIFO would block the read, a directory fail it
        raise InputError(f"{path}: {kind}, not a regular file")
    try:
        if path.stat().st_size > max_bytes:
            raise InputError(f"{path}: {corrupt} (over {max_bytes} bytes)")
        return yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        # ValueError: an integer of over 4300 digits; RecursionError: nesting thousands deep
        raise InputError(f"{path}: {corrupt} ({exc.__class__.__name__})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None


def file_kind(path: Path) -> str | None:
    """None for a regular file (links followed), else what is there instead: "missing", "a
    directory", "a FIFO", "a socket", "a device", "not a regular file"."""
    import stat

    try:
        mode = Path(path).stat().st_mode
    except FileNotFoundError:
        return "missing"
    except (OSError, ValueError):  # a dangling link, a name too long, a NUL in it
        return "missing"
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def check_regular(path: Path, max_bytes: int | None = None, missing: str = "missing") -> None:
    """Refuse, before anything opens it, a `path` that is not a regular file (a directory, a
    FIFO that would block, a device) or, with `max_bytes`, is larger: `InputError` naming the
    path. `missing` is the message for no file at all."""
    kind = file_kind(path)
    if kind == "missing":
        raise InputError(f"{path}: {missing}")
    if kind is not None:
        raise InputError(f"{path}: {kind}, not a regular file")
    if max_bytes is not None:
        size = Path(path).stat().st_size
        if size > max_bytes:
            raise InputError(f"{path}: {size} bytes, more than the {max_bytes} allowed")
