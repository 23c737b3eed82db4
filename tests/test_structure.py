"""The code's shape (issues 16, 39): no import circle among the project's modules, no source file
over 500 lines (the tests and the scripts included), agents/ in rooms by job, the command-line
scripts entry points only, one reader of config.yml. What is still left is listed here by name,
so nothing new joins it."""

from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import ROOT

PACKAGES = ("safeio", "envs", "agents", "swingmaze_controller", "benchmarks")
SCRIPTS = ("train.py", "evaluate.py", "sweep.py")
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


# --- issue 39: rooms by job -------------------------------------------------------------------

MAX_FLAT_AGENTS = 8  # modules left at the top of agents/ (what every learner shares)
SCRIPT_MODULES = {name[:-3] for name in SCRIPTS}


def test_agents_has_at_most_8_flat_modules_and_each_room_says_what_it_holds():
    flat = sorted(p.name for p in (ROOT / "agents").glob("*.py") if p.name != "__init__.py")
    assert len(flat) <= MAX_FLAT_AGENTS, flat
    rooms = sorted(p.parent for p in (ROOT / "agents").glob("*/__init__.py"))
    assert len(rooms) >= 5
    for room in rooms:
        doc = ast.get_docstring(ast.parse((room / "__init__.py").read_text()))
        assert doc, f"{room}/__init__.py: no docstring saying what lives there"
        named = {p.name for p in room.glob("*.py")} - {"__init__.py"}
        # each of the room's modules is named in its docstring, so the list cannot go stale
        assert all(name in doc for name in named), (room, sorted(named))


def test_the_scripts_import_no_script_and_none_imports_them():
    """train.py, evaluate.py and sweep.py: their logic lives in agents/cli/, so no module (tests
    included) imports a script, and a script defines nothing (imports and a call only)."""
    modules = sources()
    names = set(modules)
    tests = {f"tests.{p.stem}": p for p in sorted((ROOT / "tests").glob("*.py"))}
    found = {
        name: sorted(imports(path, name, names) & SCRIPT_MODULES)
        for name, path in {**modules, **tests}.items()
    }
    assert {name: hit for name, hit in found.items() if hit} == {}
    for script in SCRIPTS:
        tree = ast.parse((ROOT / script).read_text())
        defined = [type(node).__name__ for node in tree.body
                   if isinstance(node, ast.FunctionDef | ast.ClassDef | ast.Assign)]  # fmt: skip
        assert defined == [], (script, defined)


def test_the_scan_sees_a_script_imported(tmp_path):
    fake = tmp_path / "probe.py"
    fake.write_text("import train\nfrom evaluate import main\nfrom agents.cli import sweep\n")
    found = imports(fake, "tests.probe", set(sources()))
    assert found & SCRIPT_MODULES == {"train", "evaluate"}


def test_worlds_and_safeio_import_no_learner():
    """envs/ holds worlds only (the vec env went to agents/deep/, the value rules to safeio/):
    nothing in envs imports agents; safeio imports neither."""
    modules = sources()
    names = set(modules)
    wrong = {
        name: sorted(m for m in imports(path, name, names) if m.split(".")[0] in below)
        for name, path in modules.items()
        for top, below in (("envs", {"agents"}), ("safeio", {"agents", "envs"}))
        if name.split(".")[0] == top
    }
    assert {name: hit for name, hit in wrong.items() if hit} == {}


YAML_READS = ("yaml.safe_load", "yaml.load", "yaml.full_load", "read_yaml", "reading.read_yaml")


def config_readers(path: Path) -> list[str]:
    """The functions of `path` that parse a run's config.yml themselves: they name `config.yml`
    (or `CONFIG_FILE`) and call a YAML load (`yaml.safe_load`, `read_yaml`...)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        text = ast.unparse(node)
        if "config.yml" not in text and "CONFIG_FILE" not in text:
            continue
        calls = [n for n in ast.walk(node) if isinstance(n, ast.Call)]
        if any(ast.unparse(c.func) in YAML_READS for c in calls):
            found.append(node.name)
    return found


def test_one_reader_of_config_yml():
    """`agents.runs.run_config.read_config` (file-and-field errors, every field checked) is the
    only code that parses a run's config.yml; train.py --resume, evaluate.py and the benchmarks
    call it. (Tests read the file raw on purpose: they check what was written.)"""
    readers = {
        str(p.relative_to(ROOT)): config_readers(p)
        for p in sources().values()
        if config_readers(p)
    }
    assert readers == {"agents/runs/run_config.py": ["read_config"]}


def test_the_reader_scan_sees_a_second_reader(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import yaml\ndef hp(run):\n    return yaml.safe_load((run / 'config.yml').read_text())\n"
    )
    assert config_readers(probe) == ["hp"]


# --- issue 39: a world kind is declared once ----------------------------------------------------

# The kind's own code may name it: its record and the worlds themselves.
KIND_OWNERS = ("envs/kinds.py", "envs/maze.py", "envs/maze_family.py", "envs/compound.py",
               "envs/swing/")  # fmt: skip
# What is left, by file and count, and why: a benchmark's plan about one world (its budget),
# and the robot's benchmarks, which judge swing exports only.
KNOWN_KIND_TESTS = {
    "benchmarks/tabular.py": 3,  # the compound maze's own budget in the tabular plan
    "benchmarks/sweeps.py": 1,  # the same budget in the sweep benchmark's plan
    "benchmarks/robot_common.py": 1,  # the robot judges only the swing's exports
}


def kind_tests(path: Path, kinds) -> list[str]:
    """Where `path` decides by a world kind's name: an `==`, `!=`, `in` or `not in` with a kind
    name (`"maze"`, `("maze", "mazes")`...) on either side, or `.startswith("<kind>")`."""

    def names_a_kind(node) -> bool:
        if isinstance(node, ast.Constant):
            return isinstance(node.value, str) and node.value in kinds
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            return any(names_a_kind(e) for e in node.elts)
        return False

    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Compare):
            ops = (ast.Eq, ast.NotEq, ast.In, ast.NotIn)
            if any(isinstance(op, ops) for op in node.ops) and any(
                names_a_kind(side) for side in (node.left, *node.comparators)
            ):
                found.append(ast.unparse(node))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            if node.func.attr == "startswith" and any(names_a_kind(a) for a in node.args):
                found.append(ast.unparse(node))
    return found


def test_no_decision_by_a_kind_name_outside_its_record_and_its_world():
    """What a kind can render, play, plan, export is read from its record in envs/kinds.py
    (`declared(env, ...)`, `KINDS[...]`), not by comparing its name."""
    from envs.kinds import KINDS

    found = {}
    for path in sources().values():
        rel = str(path.relative_to(ROOT))
        if not rel.startswith(KIND_OWNERS) and (hits := kind_tests(path, set(KINDS))):
            found[rel] = len(hits)
    assert found == KNOWN_KIND_TESTS


def test_the_kind_scan_sees_a_decision_by_name(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text(
        "def f(world, spec, kind):\n"
        "    a = world.family == 'mazes'\n"
        "    b = kind not in ('maze', 'mazes')\n"
        "    c = spec.startswith('swing')\n"
        "    d = kind == 'table' or 'maze' in spec.split()\n"
        "    return a, b, c, d\n"
    )
    found = kind_tests(probe, {"maze", "mazes", "swing", "compound"})
    assert sorted(found) == ["'maze' in spec.split()", "kind not in ('maze', 'mazes')",
                             "spec.startswith('swing')", "world.family == 'mazes'"]  # fmt: skip
