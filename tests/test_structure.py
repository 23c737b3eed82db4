"""The code's shape (issues 16 and 39): no import circle among the project's modules, no source
file over 500 lines (the tests and the scripts included). What is still left is listed here by
name, so nothing new joins it."""

from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import ROOT

PACKAGES = ("safeio", "envs", "agents", "swingmaze_controller", "benchmarks")
SCRIPTS = ("train.py", "evaluate.py")
MAX_LINES = 500
KNOWN_CIRCLES: list[set[str]] = []
KNOWN_LONG: set[str] = set()


def sources() -> dict[str, Path]:
    """Module name -> file, for every module of the project (tests excluded)."""
    found = {name[:-3]: ROOT / name for name in SCRIPTS}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            found[name] = path
    return found


def imports(path: Path, name: str, modules: set[str]) -> set[str]:
    """The project's modules that `path` imports anywhere (top level, inside functions, under
    TYPE_CHECKING): `import a.b`, `from a import b` (b a module or a name of a)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            out.add(base)
            out |= {f"{base}.{alias.name}" for alias in node.names}
    return {m for m in out if m in modules and m != name}


def circles(graph: dict[str, set[str]]) -> list[set[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(component)

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_the_scan_sees_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert circles(graph) == [{"a", "b", "c"}]


def test_the_scan_sees_the_modules_of_subpackages():
    modules = sources()
    assert {"envs.swing", "envs.swing.world", "envs.swing.loop"} <= set(modules)
    loop = imports(modules["envs.swing.loop"], "envs.swing.loop", set(modules))
    assert loop == {"envs.swing.chipmunk"}


def test_no_import_circle_but_the_known_one():
    modules = sources()
    names = set(modules)
    # A package's __init__ is imported with any of its modules: only the module edges count.
    graph = {n: {m for m in imports(p, n, names) if m not in PACKAGES} for n, p in modules.items()}
    assert sorted(map(sorted, circles(graph))) == sorted(map(sorted, KNOWN_CIRCLES))


def line_counted() -> list[Path]:
    """Every Python file the line limit holds: the packages' modules, the tests and the scripts
    at the top (train.py, evaluate.py, sweep.py, ...)."""
    return [*sources().values(), *sorted(ROOT.glob("*.py")), *sorted((ROOT / "tests").glob("*.py"))]


def long_files(paths: list[Path], limit: int = MAX_LINES) -> set[str]:
    return {str(p.relative_to(ROOT)) for p in paths if len(p.read_text().splitlines()) > limit}


def test_the_line_count_sees_a_long_file(tmp_path):
    here = Path(__file__)
    assert long_files([here], limit=10) == {"tests/test_structure.py"}
    assert long_files([here], limit=10_000) == set()


def test_the_line_limit_covers_the_tests_and_every_script():
    counted = {str(p.relative_to(ROOT)) for p in line_counted()}
    assert {"sweep.py", "train.py", "tests/test_structure.py", "tests/fuzzing.py"} <= counted
    assert "envs/swing/env.py" in counted


def test_no_source_file_over_500_lines():
    assert long_files(line_counted()) == KNOWN_LONG


def test_the_swing_option_table_names_the_swings_damping_keys():
    """A twin: envs/swing/params.py's coefficients and presets are the reference, envs/options.py
    names their keys to check options without importing the swing."""
    from envs.options import DAMPING_KEYS, DAMPING_PRESET_NAMES
    from envs.swing import DEFAULT_DAMPING
    from envs.swing.params import DAMPING_PRESETS

    assert tuple(DEFAULT_DAMPING) == DAMPING_KEYS
    assert tuple(DAMPING_PRESETS) == DAMPING_PRESET_NAMES


def test_each_world_kind_is_declared_once_and_its_world_takes_exactly_its_options():
    """envs/kinds.py's records are what Gymnasium registers and what the constructors take: an
    option a world grew without its record (or a record's option no world takes) fails here."""
    import inspect

    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    import envs
    from envs.kinds import KINDS

    for name, kind in KINDS.items():
        assert kind.family == name
        assert gym.spec(kind.env_id).entry_point == kind.entry_point
        world = load_env_creator(kind.entry_point)
        assert world.family == name
        takes = set(inspect.signature(world.__init__).parameters) - {"self"}
        assert takes == set(kind.options), (name, takes ^ set(kind.options))
        assert envs.parse_spec(name if kind.default_argument is not None else f"{name}:x")[0] == (
            kind.env_id
        )


# Issue 39, docs: README.md is the way in (<= 15 KB), the rest lives in docs/ (at least three
# notes there), and a note beside the code stays short enough to walk (its measurements in docs/).
README_MAX_BYTES = 15 * 1024
NOTE_BESIDE_CODE_MAX_LINES = 400


def test_readme_is_at_most_15_kb_and_docs_holds_the_notes():
    assert len((ROOT / "README.md").read_bytes()) <= README_MAX_BYTES
    assert len(list((ROOT / "docs").glob("*.md"))) >= 3


def test_no_note_beside_the_code_over_400_lines():
    notes = [p for package in PACKAGES for p in (ROOT / package).rglob("*.md")]
    notes = [p for p in notes if "results" not in p.parts and not p.name.startswith("RESULTS")]
    assert any(p.name == "SWING.md" for p in notes)  # the scan sees the notes
    long = {
        str(p.relative_to(ROOT)): n
        for p in notes
        if (n := len(p.read_text().splitlines())) > NOTE_BESIDE_CODE_MAX_LINES
    }
    assert long == {}
