"""Load the weights of a Stable-Baselines3 `model.zip` without unpickling anything.

SB3's own loader (`BaseAlgorithm.load`) `cloudpickle.loads` every `":serialized:"` value of the
zip's `data` JSON, so a crafted run directory runs any code it likes. A run directory is data:
here the caller builds the model itself (the adapter does, from `config.yml`) and this module
reads only `policy.pth` out of the zip, with `torch.load(..., weights_only=True)` (tensors and
plain containers, nothing else), checks every tensor against the model's own parameters (the
same names, shapes and dtypes) and copies them in with `load_state_dict`. The `data` JSON must
be present and be a JSON object, but none of its values is decoded; the optimizer's state, the
training counters and SB3's other members are not read (a loaded run is evaluated or exported,
not trained on).

Sizes are capped (the zip, the number of members, each member decompressed) and the file must
be a regular file. Any problem raises `InputError` naming the file. `load_npz` gives `.npz` run
files (Q-tables, genomes) the same caps, with `allow_pickle=False`.
"""

from __future__ import annotations

import io
import json
import os
import stat
import warnings
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from envs.grid import check_npy_header
from safeio.errors import InputError
from safeio.reading import check_regular

if TYPE_CHECKING:
    import torch

MAX_ZIP_BYTES = 256 * 2**20
MAX_MEMBER_BYTES = 256 * 2**20
MAX_MEMBERS = 64
DATA_MEMBER = "data"
POLICY_MEMBER = "policy.pth"
OPTIMIZER_MEMBER = "policy.optimizer.pth"
# What zipfile and zlib raise on a damaged or unsupported archive (encrypted members raise
# RuntimeError, unknown compression NotImplementedError).
ZIP_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, OSError,
              RuntimeError, NotImplementedError, ValueError)  # fmt: skip


def key_difference(expected, found) -> str | None:
    """How the keys of `found` differ from `expected`'s: `lacks K` (the first missing key, in
    order) or `has unexpected K`; None when they are the same."""
    missing = sorted(set(expected) - set(found))
    extra = sorted(set(found) - set(expected))
    if missing:
        return f"lacks {missing[0]}"
    return f"has unexpected {extra[0]}" if extra else None


def read_capped(path: Path, limit: int | None = None) -> bytes:
    """The bytes of a regular file of at most `limit` (MAX_ZIP_BYTES) bytes; never blocks on a
    FIFO or reads a device."""
    limit = MAX_ZIP_BYTES if limit is None else limit
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise InputError(
            f"{path}: cannot read ({exc.strerror or exc.__class__.__name__})"
        ) from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):  # (before fdopen, which refuses a directory itself)
        os.close(fd)
        raise InputError(f"{path}: not a regular file")
    with os.fdopen(fd, "rb") as file:
        if info.st_size > limit:
            raise InputError(f"{path}: {info.st_size} bytes, more than the {limit} allowed")
        blob = file.read(limit + 1)
    if len(blob) > limit:
        raise InputError(f"{path}: more than the {limit} bytes allowed")
    return blob


def read_members(
    path: Path, blob: bytes, names: tuple[str, ...], optional: tuple[str, ...] = ()
) -> dict[str, bytes]:
    """The named members of the zip `blob` (all required, but those in `optional`: present
    once or absent), each at most MAX_MEMBER_BYTES."""
    if not blob:
        raise InputError(f"{path}: empty file, not a model")
    try:
        archive = zipfile.ZipFile(io.BytesIO(blob))
    except ZIP_ERRORS as exc:
        raise InputError(f"{path}: not a model zip ({exc.__class__.__name__})") from None
    with archive:
        infos = archive.infolist()
        if len(infos) > MAX_MEMBERS:
            raise InputError(f"{path}: {len(infos)} members, more than the {MAX_MEMBERS} allowed")
        listed = [info.filename for info in infos]
        members: dict[str, bytes] = {}
        for name in names:
            count = listed.count(name)
            if count == 0 and name in optional:
                continue
            if count != 1:
                problem = "missing" if count == 0 else f"{count} times"
                raise InputError(f"{path}: member {name} {problem}")
            info = archive.getinfo(name)
            if info.is_dir() or info.file_size > MAX_MEMBER_BYTES:
                raise InputError(f"{path}: member {name} is not a file of at most "
                                 f"{MAX_MEMBER_BYTES} bytes")  # fmt: skip
            try:
                with archive.open(info) as member:
                    data = member.read(MAX_MEMBER_BYTES + 1)
            except ZIP_ERRORS as exc:
                raise InputError(
                    f"{path}: member {name} unreadable ({exc.__class__.__name__})"
                ) from None
            if len(data) > MAX_MEMBER_BYTES:
                raise InputError(f"{path}: member {name} is more than {MAX_MEMBER_BYTES} bytes")
            members[name] = data
    return members


def load_npz(path: Path, max_bytes: int, what: str = "file") -> dict[str, np.ndarray]:
    """Every array of the `.npz` at `path`, refusing pickled objects, a file or a decompressed
    total over `max_bytes` (a 2 MB zip may inflate to gigabytes), FIFOs and devices."""
    path = Path(path)
    check_regular(path, missing=f"no {what} in this run")
    return load_npz_bytes(read_capped(path, max_bytes), path, max_bytes, what)


def load_npz_bytes(blob: bytes, path, max_bytes: int, what: str = "file") -> dict[str, np.ndarray]:
    """`load_npz` on the bytes of an `.npz` (a member of a zip); `path` names it in errors."""
    try:
        with zipfile.ZipFile(io.BytesIO(blob)) as archive:
            infos = archive.infolist()
            total = sum(info.file_size for info in infos)
            if len(infos) > MAX_MEMBERS or total > max_bytes:
                raise InputError(
                    f"{path}: {len(infos)} arrays of {total} bytes unpacked, more than the "
                    f"{max_bytes} bytes a {what} of this run may hold"
                )
            # Every member a .npy holding the data its header claims: np.load would return
            # another member's raw bytes, and allocate whatever size a header claims.
            for info in infos:
                where = f"{path}: corrupt {what}: member {info.filename!r}"
                if not info.filename.endswith(".npy"):
                    raise InputError(f"{where} is not an array")
                with archive.open(info) as member:
                    check_npy_header(member, info.file_size, where)
        with np.load(io.BytesIO(blob), allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except InputError:
        raise
    except (*ZIP_ERRORS, KeyError, OverflowError) as exc:
        raise InputError(f"{path}: corrupt {what} ({exc.__class__.__name__})") from None


def check_data(path: Path, raw: bytes) -> None:
    """SB3's `data` member must be a JSON object; its values are never decoded."""
    try:
        data = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise InputError(
            f"{path}: member {DATA_MEMBER} is not JSON ({exc.__class__.__name__})"
        ) from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: member {DATA_MEMBER} is not a JSON object")


def torch_load(raw: bytes):
    """`torch.load` with `weights_only=True` (tensors and plain containers, nothing else) and
    no warnings (a warning would break the one-line error contract); raises what torch raises."""
    import torch  # only here: loading a Q-table or a genome needs no torch

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)


def read_state_dict(path: Path, raw: bytes, expected: dict[str, torch.Tensor]) -> dict:
    """`policy.pth` loaded with weights_only=True and checked against `expected` tensors."""
    import torch

    where = f"{path}: member {POLICY_MEMBER}"
    try:
        state = torch_load(raw)
    except Exception as exc:  # noqa: BLE001 - any failure on untrusted bytes is bad input
        raise InputError(f"{where} is not a weights file ({exc.__class__.__name__})") from None
    if not isinstance(state, dict) or not all(isinstance(k, str) for k in state):
        raise InputError(f"{where} is not a dictionary of tensors")
    problem = key_difference(expected, state)
    if problem:
        raise InputError(f"{where} {problem} (another algorithm or network?)")
    for key, want in expected.items():
        got = state[key]
        if not isinstance(got, torch.Tensor) or got.layout != torch.strided:
            raise InputError(f"{where}: {key} is not a dense tensor")
        if got.shape != want.shape or got.dtype != want.dtype:
            raise InputError(
                f"{where}: {key} is {got.dtype} {tuple(got.shape)}, "
                f"the network needs {want.dtype} {tuple(want.shape)}"
            )
    return state


def load_sb3_weights(
    model, path: Path, extra: tuple[str, ...] = (), optional: tuple[str, ...] = ()
) -> dict[str, bytes]:
    """Copy the policy weights of the SB3 zip at `path` into `model` (already built); the
    `extra` members (required, but those also in `optional`) are read in the same pass and
    returned, as bytes."""
    path = Path(path)
    names = (DATA_MEMBER, POLICY_MEMBER, *extra)
    members = read_members(path, read_capped(path), names, optional)
    check_data(path, members[DATA_MEMBER])
    expected = model.policy.state_dict()
    state = read_state_dict(path, members[POLICY_MEMBER], expected)
    try:
        model.policy.load_state_dict(state, strict=True)
    except (RuntimeError, ValueError, TypeError) as exc:
        raise InputError(
            f"{path}: weights do not fit the network ({exc.__class__.__name__})"
        ) from None
    return {name: members[name] for name in extra if name in members}


def load_sb3_optimizer(model, path: Path, raw: bytes) -> None:
    """The optimizer state `raw` (the zip's OPTIMIZER_MEMBER, read by `load_sb3_weights`) into
    `model.policy.optimizer` (a resumed run), with the same weights-only loader."""
    import torch

    where = f"{path}: member {OPTIMIZER_MEMBER}"
    try:
        state = torch_load(raw)
        if not isinstance(state, dict):
            raise TypeError("not a mapping")
        optimizer = model.policy.optimizer
        optimizer.load_state_dict(state)
        for group in optimizer.param_groups:
            for param in group["params"]:
                for value in optimizer.state.get(param, {}).values():
                    if (
                        isinstance(value, torch.Tensor)
                        and value.ndim
                        and value.shape != param.shape
                    ):
                        raise ValueError("a moment of the wrong shape")
    except Exception as exc:  # noqa: BLE001 - any failure on untrusted bytes is bad input
        raise InputError(
            f"{where} is not this model's optimizer state ({exc.__class__.__name__})"
        ) from None
