"""The code's shape (issue 16): no import circle among the project's modules, no source file
over 600 lines. What is still left is listed here by name, so nothing new joins it."""

from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import ROOT

PACKAGES = ("safeio", "envs", "agents", "swingmaze_controller", "benchmarks")
SCRIPTS = ("train.py", "evaluate.py")
MAX_LINES = 600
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


def test_no_source_file_over_600_lines():
    long = {
        str(p.relative_to(ROOT))
        for p in sources().values()
        if len(p.read_text().splitlines()) > MAX_LINES
    }
    assert long == KNOWN_LONG


def test_the_swing_option_table_names_the_swings_damping_keys():
    from envs.options import DAMPING_KEYS, DAMPING_PRESET_NAMES
    from envs.swing import DEFAULT_DAMPING
    from envs.swing.params import DAMPING_PRESETS

    assert tuple(DEFAULT_DAMPING) == DAMPING_KEYS
    assert tuple(DAMPING_PRESETS) == DAMPING_PRESET_NAMES


def test_the_swing_option_table_names_the_swings_observations_rewards_and_modes():
    from envs.options import WORLD_OPTIONS
    from envs.swing import MODES, REWARDS
    from envs.swing.env import OBSERVATIONS

    rules = WORLD_OPTIONS["Swing-v0"]
    assert rules["observation"].choices == OBSERVATIONS
    assert rules["reward"].choices == REWARDS
    assert rules["mode"].choices == MODES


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
