"""What the fuzz tests share (tests/test_fuzz_*.py): hypothesis settings, outcome checks,
mutation strategies and the valid base files (one small real run of each kind).

Fuzzing (issue 15): hypothesis drives every reader of a file a user or a stranger may hand
us, and every flag of train.py and evaluate.py. The only allowed outcomes are success or the
project's clean error: `InputError` (the CLIs: exit 2 with exactly one `error: ` line on stderr),
`ControllerError` for the robot-side controller. Never another exception, never a hang (an alarm
stops each example), never unbounded memory (each example may grow the process's peak resident
memory by at most 512 MiB).

Two kinds of input for each reader: arbitrary bytes or text, and a valid file (written by a
real run of each learner, built once per module) with one structured mutation: a wrong type in
one field, a huge number, NaN, a negative, deep nesting, look-alike letters ('Ｓ', 'ß', 'ſ') as
tokens, a BOM, CRLF, empty, truncated, flipped bits.

Each bug the fuzzing found is fixed and pinned by a test of its own (`test_found_*` for the
readers, `test_bug_*` for --resume and the controller). Every hypothesis test is derandomized
(the same examples on every run, so CI is reproducible) and keeps no example database;
FUZZ_SCALE=10 makes a longer random hunt.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import io
import itertools
import json
import math
import os
import resource
import shutil
import signal
import warnings
import zipfile
from pathlib import Path

import numpy as np
import onnx
import pytest
import yaml
from hypothesis import HealthCheck, assume, currently_in_test_context, given, settings
from hypothesis import event as hypothesis_event
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import envs
import swingmaze_controller as controller
from agents import ALGOS
from agents.cli import evaluate, train
from agents.cli.common import run_main
from agents.evolution.genome import read_genome
from agents.runs.run_config import read_config
from agents.runs.training import load_run
from agents.tabular.qtable import load_qtable
from envs.compound import parse_layout, resolve_layout
from envs.grid import load_grid, parse_csv
from envs.kinds import WORLD_OPTIONS
from envs.maze import MAZE_DIR, resolve_maze
from safeio.errors import InputError

pytestmark = pytest.mark.hostile

ROOT = Path(__file__).resolve().parent.parent


# FUZZ_SCALE=10 runs ten times the examples, random rather than derandomized: a bug hunt, not CI.
SCALE = float(os.environ.get("FUZZ_SCALE", "1"))


def fuzz(examples: int):
    return settings(
        max_examples=max(1, round(examples * SCALE)),
        deadline=None,
        derandomize=SCALE == 1,
        database=None,
        suppress_health_check=[
            HealthCheck.function_scoped_fixture,
            HealthCheck.too_slow,
            HealthCheck.filter_too_much,
            HealthCheck.data_too_large,
        ],
    )


# --- outcomes -----------------------------------------------------------------------------------
class Hang(Exception):  # noqa: N818 - the name says what happened
    """An example ran past its time limit."""


REFUSED = object()  # what `attempt` returns for a clean refusal
# The alarms' `seconds` are what an example takes on an idle machine with a wide margin; the
# suite must pass on one 4x slower beside 4 busy processes (issue 38): 10x.
HANG_SCALE = 10


def event(name: str) -> None:
    """Count an outcome in hypothesis's statistics (`--hypothesis-show-statistics`)."""
    if currently_in_test_context():
        hypothesis_event(name)


# Warnings a real CLI run would not print (Python's default filters ignore them).
SILENT_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


@contextlib.contextmanager
def limits(seconds: float = 20.0, megabytes: int | None = 512):
    """Fail with Hang after `seconds` x HANG_SCALE (the alarm repeats each second, and Hang is
    raised at the end even if the code under test caught it); with `megabytes`, fail when the
    process's peak resident memory grew by more than that (memory really used, not merely
    reserved). The alarm is a hang guard, not a timing: scaled for a loaded, slower machine."""
    seconds *= HANG_SCALE
    fired = []

    def on_alarm(signum, frame):
        fired.append(True)
        raise Hang(f"still running after {seconds} s")

    peak_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds, 1.0)
    try:
        yield
    except Hang:
        pass  # raised below, without the frames it interrupted (they may be thousands deep)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    if fired:
        raise Hang(f"still running after {seconds} s")
    grown = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak_before) >> 10
    assert megabytes is None or grown <= megabytes, f"peak memory grew by {grown} MiB"


def attempt(call, *args, errors=(InputError,), seconds=20.0, megabytes=512):
    """`call(*args)`: its result, or REFUSED when it raised one of `errors` with a message.
    Any other exception propagates (and fails the test)."""
    name = getattr(call, "__qualname__", "call")
    with limits(seconds, megabytes), no_deep_traceback():
        try:
            result = call(*args)
        except errors as exc:
            assert str(exc).strip(), f"{type(exc).__name__} without a message"
            event(f"{name}: refused")
            return REFUSED
    event(f"{name}: ok")
    return result


@contextlib.contextmanager
def no_deep_traceback():
    """A RecursionError, reported without its thousands of frames (Python 3.11 gives some of
    them no line number, and pytest then fails to print the report)."""
    try:
        yield
    except RecursionError as exc:
        raise AssertionError(f"RecursionError: {exc}") from None


def cli(main, argv: list[str], capfd, seconds: float = 60.0) -> tuple[int, str, str]:
    """Run a CLI's main in-process as `python train.py ARGV` runs it: (exit code, stdout,
    stderr); asserts the contract (exit 0, or exit 2 with one `error: ` line and no warning)."""
    capfd.readouterr()
    with limits(seconds), no_deep_traceback(), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = run_main(main, argv)
        except SystemExit as exc:
            code = exc.code
    out, err = capfd.readouterr()
    event(f"{main.__module__} exit {code}")
    shown = [w for w in caught if not issubclass(w.category, SILENT_WARNINGS)]
    assert code in (0, 2), f"exit {code!r} for {argv!r}\nstderr: {err[-3000:]}"
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), (argv, err[-3000:])
        assert not shown, (argv, [str(w.message) for w in shown])
    return code, out, err


# --- strategies ---------------------------------------------------------------------------------
LOOKALIKES = ["Ｓ", "Ｇ", "ß", "ſ", "ı", "０", "１", "\ufeff", "\u00a0", "\u202e", "é", "\x00"]
HUGE_INTS = [2**31, 2**53 + 1, 2**63 - 1, 2**63, 2**64, -(2**63) - 1, 10**30, 10**400]
SPECIAL_FLOATS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0.0]


def nested(depth: int, leaf=0):
    value = leaf
    for _ in range(depth):
        value = [value]
    return value


SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from(HUGE_INTS),
    st.floats(),
    st.sampled_from(SPECIAL_FLOATS),
    st.text(max_size=12),
    st.sampled_from(LOOKALIKES),
)
JSON_VALUES = st.one_of(
    st.recursive(
        SCALARS,
        lambda inner: (
            st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
        ),
        max_leaves=10,
    ),
    st.integers(20, 120).map(nested),  # deep nesting
)


def paths_of(doc, prefix=(), depth=3):
    """Paths to every value of a JSON-like document (the first and last of a list), `depth`
    levels down."""
    yield prefix
    if depth == 0:
        return
    if isinstance(doc, dict):
        for key, value in doc.items():
            yield from paths_of(value, (*prefix, key), depth - 1)
    elif isinstance(doc, list) and doc:
        for i in sorted({0, len(doc) - 1}):
            yield from paths_of(doc[i], (*prefix, i), depth - 1)


def mutate_document(data, doc):
    """`doc` with one structured mutation at a path drawn from it: replaced by an arbitrary
    JSON value, deleted, or (a mapping or list) given one more element."""
    doc = copy.deepcopy(doc)
    path = data.draw(st.sampled_from(list(paths_of(doc))), label="path")
    op = data.draw(st.sampled_from(["replace", "replace", "delete", "add"]), label="op")
    value = data.draw(JSON_VALUES, label="value")
    if not path:
        return value if op != "add" else [doc, value]
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    last = path[-1]
    if op == "delete":
        del parent[last]
    elif op == "add" and isinstance(parent[last], dict):
        parent[last][data.draw(st.text(max_size=8), label="new key")] = value
    elif op == "add" and isinstance(parent[last], list):
        parent[last].append(value)
    else:
        parent[last] = value
    return doc


def mutate_bytes(data, blob: bytes) -> bytes:
    """`blob` truncated, with bits flipped, a span overwritten, zeroed or deleted, or bytes
    inserted."""
    op = data.draw(st.sampled_from(["truncate", "flip", "flip", "overwrite", "zero", "delete",
                                    "insert"]), label="byte op")  # fmt: skip
    n = len(blob)
    at = data.draw(st.integers(0, max(n - 1, 0)), label="at")
    if op == "truncate":
        return blob[:at]
    out = bytearray(blob)
    if op == "flip":
        for pos in data.draw(st.lists(st.integers(0, max(n - 1, 0)), min_size=1, max_size=8)):
            out[pos] ^= 1 << data.draw(st.integers(0, 7))
        return bytes(out)
    size = data.draw(st.integers(1, 64), label="size")
    if op == "overwrite":
        out[at : at + size] = data.draw(st.binary(min_size=size, max_size=size))
    elif op == "zero":
        out[at : at + size] = bytes(len(out[at : at + size]))
    elif op == "delete":
        del out[at : at + size]
    else:
        out[at:at] = data.draw(st.binary(min_size=1, max_size=size))
    return bytes(out)


def mutate_text(data, text: str, tokens: list[str]) -> str:
    """`text` with one textual mutation: a character replaced by a token, a token inserted, a
    span deleted, truncated, a BOM, CRLF or CR line ends, a line duplicated or dropped,
    blank or tab-indented lines, empty."""
    op = data.draw(st.sampled_from(["replace", "replace", "insert", "delete", "truncate", "bom",
                                    "crlf", "cr", "dup_line", "drop_line", "blank_line",
                                    "indent", "empty", "swap_lines"]), label="text op")  # fmt: skip
    at = data.draw(st.integers(0, max(len(text) - 1, 0)), label="at")
    token = data.draw(st.sampled_from(tokens) | st.text(max_size=3), label="token")
    lines = text.splitlines(keepends=True)
    line = data.draw(st.integers(0, max(len(lines) - 1, 0)), label="line")
    if op == "replace":
        return text[:at] + token + text[at + 1 :]
    if op == "insert":
        return text[:at] + token + text[at:]
    if op == "delete":
        return text[:at] + text[at + data.draw(st.integers(1, 8)) :]
    if op == "truncate":
        return text[:at]
    if op == "bom":
        return "\ufeff" + text
    if op == "crlf":
        return text.replace("\n", "\r\n")
    if op == "cr":
        return text.replace("\n", "\r")
    if op == "empty":
        return data.draw(st.sampled_from(["", "\n", " \n\t\n", "\ufeff", "\r\n"]))
    if not lines:
        return text
    if op == "dup_line":
        lines.insert(line, lines[line])
    elif op == "drop_line":
        del lines[line]
    elif op == "blank_line":
        lines.insert(line, data.draw(st.sampled_from(["\n", "   \n", "# comment\n", "\t\n"])))
    elif op == "indent":
        lines[line] = data.draw(st.sampled_from([" ", "\t", "  "])) + lines[line]
    else:
        other = data.draw(st.integers(0, len(lines) - 1))
        lines[line], lines[other] = lines[other], lines[line]
    return "".join(lines)


# --- the valid base files: one small real run of each kind --------------------------------------
RUNS = {
    "q": ["--algo", "q", "--env", "maze:regular-3x3", "--episodes", "5"],
    "es": ["--algo", "es", "--env", "maze:regular-3x3", "--episodes", "5"],
    "dqn": ["--algo", "dqn", "--env", "maze:regular-3x3", "--timesteps", "100"],
    "swing-grid": ["--algo", "bqsa", "--env", "swing:combined", "--episodes", "1",
                   "--hp", "env.observation=discrete", "env.grid=[5,6]", "env.episode_seconds=1"],
}  # fmt: skip
EXPORTS = ("q", "dqn", "swing-grid")  # a maze table, an ONNX network, a swing grid table
_fresh = itertools.count()


@pytest.fixture(scope="session")
def base(tmp_path_factory):
    """name -> run directory, and name + '-export' -> its export directory."""
    root = tmp_path_factory.mktemp("fuzz-base")
    made = {}
    with contextlib.redirect_stdout(io.StringIO()):
        for name, args in RUNS.items():
            made[name] = root / name
            assert train.main([*args, "--run-dir", str(made[name])]) == 0
        for name in EXPORTS:
            made[f"{name}-export"] = root / f"{name}-export"
            assert evaluate.main([str(made[name]), "--export", str(made[f"{name}-export"])]) == 0
    return made


def fresh(base_dir: Path, tmp_path: Path) -> Path:
    """A copy of a base directory that one example may damage."""
    return Path(shutil.copytree(base_dir, tmp_path / f"{base_dir.name}-{next(_fresh)}"))


# --- pieces more than one fuzz file uses ----------------------------------------------------
def write_zip(path: Path, members: dict[str, bytes]) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    path.write_bytes(buffer.getvalue())


def npy_bytes(header: str, payload: bytes) -> bytes:
    """A version 1.0 .npy file with this header text (padded as numpy pads it)."""
    raw = header.encode("latin1", errors="replace")
    pad = (64 - (10 + len(raw) + 1) % 64) % 64
    raw += b" " * pad + b"\n"
    return b"\x93NUMPY\x01\x00" + len(raw).to_bytes(2, "little") + raw + payload


NPY_SHAPES = ["(3, 4)", "(4, 3)", "(1, 1)", "(0, 4)", "(12,)", "()", "(3, 4, 1)", "(-1, 4)",
              "(274877906944,)", "(1048576, 1048576)", "(100000000000000000000000000000,)",
              "(2, 2**3)", "(3.0, 4)", "(3, 'a')", "[3, 4]", "(1025, 1025)"]  # fmt: skip


NPY_DTYPES = ["<i8", "<i4", "|u1", "<u8", ">i2", "|i1", "<f8", "|b1", "<c16", "<U3", "|S2",
              "<M8[s]", "|O", "zz", "[('a', '<i8')]", "('<i8', (2,))", "<i8"]  # fmt: skip


YAML_FRAGMENTS = [
    "!!python/object/apply:os.system ['echo pwned']", "!!python/name:os.system", "&a [*a]",
    "*undefined", "!!binary AAAA", "2001-12-14", "0x1F", "0o17", "1_000", ".nan", "-.inf", "~",
    "{? [1]: 2}", "[1, [2, [3]]", "'unterminated", "\"\\x00\"", "!!set {a, b}", "<<: {a: 1}",
    "|\n  block", "@", "`", "%YAML 1.1", "---", "...", "\t", "{a: 1, a: 2}", "Ｓ", "ß", "\ufeff",
    "[" * 40 + "]" * 40, "-1", "0", "1e999", "2.5", "true", "yes", "on", "null", "[]", "{}",
]  # fmt: skip


def compare(runs: list[Path], capfd, data, tmp_path: Path) -> None:
    extra = data.draw(st.sampled_from([[], [], ["--json"], ["--plot"]]), label="compare flags")
    if extra == ["--plot"]:
        extra = ["--plot", str(tmp_path / f"curves-{next(_fresh)}.png")]
    code, out, _ = cli(evaluate.main, ["--compare", *map(str, runs), *extra], capfd)
    if code == 0 and extra == ["--json"]:
        assert isinstance(json.loads(out), list)
