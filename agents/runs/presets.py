"""Presets: `hyperparams/<algo>.yml` entries chosen by what the world is, not by its name.

Entry keys, merged in this order (a later entry overrides an earlier one, key by key; world
options in `env_kwargs` merge the same way):

1. `default`: every world;
2. the world's kind: `maze`, `compound`, `swing`;
3. rules, in file order: `<kind> where <property> <op> <number> [and <property> <op> <number>]`,
   e.g. `maze where optimal_steps >= 100 and starts == 1`, over the world's properties
   (`world_properties`: `free_cells`, `starts`, `goals`, `optimal_steps` (the longest shortest
   path from a start), `loops` (1 if some cells are joined by more than one route, else 0),
   `rows`, `cols`); ops `<`, `<=`, `>`, `>=`, `==`, `!=`;
4. an exact `--env` spec (for a user's own preset files; the bundled ones name no maze);
5. a named preset, `train.py --preset NAME`: the entry keyed `NAME` (any key that is not one of
   the above), e.g. `first-wave`, the first wave's constant e-greedy settings, for the
   reproduction tables. A named entry may hold world-kind sub-entries (`maze:`, `swing:`...)
   that apply on that kind only.

A value may be a formula, a string starting with `=`: `n_episodes: =max(500, 4 * starts)`,
`epsilon_decay: =0.8 * n_episodes`. A formula reads the world's properties and the other
settings' numeric values (`n_episodes` is the run's episode budget, `--episodes` included), with
`+ - * / // **`, `min`, `max`, `round`, `int`, `sqrt`, `log`, `ceil` (one argument each but
`min` and `max`); world options (`env_kwargs`) may be formulas but are not readable by name. It
is computed over its parsed syntax tree, never by `eval` (a preset file is data), and every
value on the way must be a finite number within 2**63.

`resolve_preset` returns the merged settings and where each came from; `train.py` records both
in `config.yml` (`preset.sources`, `preset.world`).
"""

from __future__ import annotations

import ast
import math
import operator
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from envs.kinds import KINDS as WORLD_KINDS
from safeio.errors import InputError, did_you_mean

HYPERPARAMS_DIR = Path(__file__).resolve().parents[2] / "hyperparams"
KINDS = tuple(WORLD_KINDS)  # the world kinds (envs/kinds.py): maze, mazes, compound, swing
PROPERTIES = ("free_cells", "starts", "goals", "optimal_steps", "loops", "rows", "cols")
OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge,
       "==": operator.eq, "!=": operator.ne}  # fmt: skip
RULE = re.compile(r"^(?P<kind>\w+)\s+where\s+(?P<conds>.+)$")
COND = re.compile(r"^\s*(?P<prop>\w+)\s*(?P<op><=|>=|==|!=|<|>)\s*(?P<num>-?[0-9.]+)\s*$")
FUNCTIONS = {"min": min, "max": max, "round": round, "int": int, "sqrt": math.sqrt,
             "log": math.log, "ceil": math.ceil}  # fmt: skip
BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
          ast.Div: operator.truediv, ast.FloorDiv: operator.floordiv,
          ast.Pow: operator.pow}  # fmt: skip
MAX_FORMULA = 200  # characters
MAX_INT = 2**63  # the largest integer a formula may reach, on the way or at the end


class Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading `1e-3` as the number it is: YAML 1.1 wants a dot and a
    signed exponent (`1.0e-3`) and reads `1e-3` as a string, YAML 1.2 and every user a float.
    Used for preset files and `--hp` values."""


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


@dataclass(frozen=True)
class Rule:
    """A `<kind> where ...` entry key, parsed."""

    key: str
    kind: str
    conditions: tuple[tuple[str, str, float], ...]

    def matches(self, kind: str, properties: dict[str, float]) -> bool:
        return self.kind == kind and all(
            prop in properties and OPS[op](properties[prop], number)
            for prop, op, number in self.conditions
        )


def parse_rule(key: str, source: str) -> Rule | None:
    """The rule a key states, None for a plain key; a malformed rule is an InputError."""
    m = RULE.match(key)
    if m is None:
        return None
    where = f"{source}: entry {key!r}"
    if m["kind"] not in KINDS:
        raise InputError(f"{where}: unknown world kind {m['kind']!r} (known: {', '.join(KINDS)})")
    conditions = []
    for text in re.split(r"\s+and\s+", m["conds"]):
        c = COND.match(text)
        if c is None:
            raise InputError(f"{where}: cannot read condition {text!r} (e.g. free_cells >= 400)")
        if c["prop"] not in PROPERTIES:
            raise InputError(
                f"{where}: unknown property {c['prop']!r} (known: {', '.join(PROPERTIES)})"
            )
        try:
            number = float(c["num"])
        except ValueError:
            raise InputError(f"{where}: {c['num']!r} is not a number") from None
        conditions.append((c["prop"], c["op"], number))
    return Rule(key, m["kind"], tuple(conditions))


def read_presets(algo: str, directory: Path = HYPERPARAMS_DIR) -> tuple[dict[str, dict], str]:
    path = directory / f"{algo}.yml"
    if not path.is_file():
        return {}, str(path)
    try:
        presets = yaml.load(path.read_text(), Loader=Loader) or {}  # noqa: S506 (safe)
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not a YAML preset file ({exc.__class__.__name__})") from None
    if not isinstance(presets, dict) or not all(
        isinstance(v, dict) or v is None for v in presets.values()
    ):
        raise InputError(f"{path}: expected entries of key: value settings")
    return {str(k): v or {} for k, v in presets.items()}, str(path)


def check_key(key: str, source: str) -> None:
    """A key that starts like a rule (`maze when ...`) but is not one is an error, not a
    named preset that silently never applies."""
    words = key.split()
    if len(words) > 1 and words[0] in KINDS and RULE.match(key) is None:
        raise InputError(
            f"{source}: entry {key!r}: a rule reads `{words[0]} where <property> <op> <number>`"
        )


def is_world_key(key: str) -> bool:
    """`default`, a kind, a rule or an exact spec: an entry chosen by the world, not by name."""
    return key == "default" or key in KINDS or key.partition(":")[0] in KINDS or bool(
        RULE.match(key)
    )


def named_presets(algo: str, directory: Path = HYPERPARAMS_DIR) -> list[str]:
    presets, _ = read_presets(algo, directory)
    return [k for k in presets if not is_world_key(k)]


def matching_entries(
    presets: dict[str, dict],
    spec: str,
    properties: dict[str, float],
    source: str,
    name: str | None = None,
) -> list[tuple[str, dict]]:
    """(key, settings) of the entries that apply to this world, in merge order."""
    kind = spec.partition(":")[0]
    keys = [k for k in ("default", kind) if k in presets]
    for key in presets:
        check_key(key, source)
        rule = parse_rule(key, source)
        if rule is not None and rule.matches(kind, properties):
            keys.append(key)
    if spec in presets and spec not in keys:
        keys.append(spec)
    entries = [(k, presets[k]) for k in keys]
    if name is not None:
        names = [k for k in presets if not is_world_key(k)]
        if name not in names:
            raise InputError(
                f"--preset {name}: not in {source}{did_you_mean(name, names)} "
                f"(named presets: {', '.join(names) or 'none'})"
            )
        own = {k: v for k, v in presets[name].items() if k not in KINDS}
        entries.append((name, own))
        for sub in KINDS:
            if sub in presets[name] and not isinstance(presets[name][sub], dict | type(None)):
                raise InputError(f"{source}: entry {name!r}: {sub} must hold key: value settings")
        if presets[name].get(kind):
            entries.append((f"{name}.{kind}", presets[name][kind]))
    return entries


def resolve_preset(
    algo: str,
    spec: str,
    properties: dict[str, float] | None = None,
    name: str | None = None,
    directory: Path = HYPERPARAMS_DIR,
) -> tuple[dict[str, Any], dict[str, str]]:
    """(merged settings, {setting: the entry that set it}); formulas are left as written
    (`evaluate_formulas` computes them once the budget is known). Without `properties` no
    rule entry applies."""
    presets, source = read_presets(algo, directory)
    properties = properties or {}
    merged: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for key, entry in matching_entries(presets, spec, properties, source, name):
        if not isinstance(entry, dict):
            raise InputError(f"{source}: entry {key!r} must hold key: value settings")
        for name, value in entry.items():
            if name == "env_kwargs":
                if not isinstance(value, dict):
                    raise InputError(f"{source}: entry {key!r}: env_kwargs must be a mapping")
                merged["env_kwargs"] = {**merged.get("env_kwargs", {}), **value}
                sources.update({f"env.{k}": key for k in value})
            else:
                merged[name] = value
                sources[name] = key
    return merged, sources


def is_formula(value: Any) -> bool:
    return isinstance(value, str) and value.startswith("=")


def parse_formula(text: str, where: str) -> ast.Expression:
    """The syntax tree of `=<expression>`; too long or unreadable is an InputError."""
    body = text[1:].strip()
    if len(body) > MAX_FORMULA:
        raise InputError(f"{where}: formula longer than {MAX_FORMULA} characters")
    try:
        return ast.parse(body, mode="eval")
    except (SyntaxError, ValueError, UnicodeError, RecursionError, MemoryError):
        raise InputError(f"{where}: cannot read formula {text!r}") from None


def formula_names(text: str, where: str) -> set[str]:
    tree = parse_formula(text, where)
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - set(FUNCTIONS)


def checked_number(x: Any, text: str, where: str) -> int | float:
    """A plain int or float within bounds: no bool, no complex, no huge integer."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise InputError(f"{where}: {text!r} does not give a real number")
    if isinstance(x, int) and abs(x) > MAX_INT:
        raise InputError(f"{where}: {text!r} gives a number beyond 2**63")
    if isinstance(x, float) and not math.isfinite(x):
        raise InputError(f"{where}: {text!r} is not finite")
    return x


def evaluate_formula(text: str, names: dict[str, float], where: str) -> float | int:
    """The value of `=<expression>` over `names`, computed from its syntax tree; every
    intermediate value is a bounded int or float, so nothing can hang or fill the memory."""
    tree = parse_formula(text, where)

    def value(node: ast.AST) -> int | float:
        return checked_number(raw(node), text, where)

    def raw(node: ast.AST):
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return node.value
        if isinstance(node, ast.Name):
            if node.id not in names:
                known = ", ".join(sorted(names))
                raise InputError(f"{where}: unknown name {node.id!r} in {text!r} (known: {known})")
            return names[node.id]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = value(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in BINARY:
            left, right = value(node.left), value(node.right)
            if isinstance(node.op, ast.Pow) and (
                abs(right) > 64 or (isinstance(left, int) and abs(left) > 2**16)
            ):
                raise InputError(f"{where}: power too large in {text!r}")
            return BINARY[type(node.op)](left, right)
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in FUNCTIONS
            and not node.keywords
            and (node.func.id in ("min", "max") or len(node.args) == 1)
        ):
            return FUNCTIONS[node.func.id](*(value(a) for a in node.args))
        raise InputError(
            f"{where}: {text!r} may use numbers, names, + - * / // ** and "
            f"{', '.join(FUNCTIONS)} (one argument but for min and max) only"
        )

    try:
        result = value(tree.body)
    except InputError:
        raise
    except (ZeroDivisionError, OverflowError, ValueError, TypeError, RecursionError) as exc:
        raise InputError(f"{where}: cannot compute {text!r} ({exc})") from None
    if isinstance(result, float) and result.is_integer() and abs(result) < 2**53:
        return int(result)
    return result


def evaluate_formulas(
    settings: dict[str, Any], names: dict[str, float], sources: dict[str, str]
) -> dict[str, Any]:
    """`settings` with every formula replaced by its value (`env_kwargs` values included).
    A formula reads the world's properties and the other top-level settings' numeric values,
    formula or not (a cycle is an error); world options are not readable by name."""
    names = dict(names)
    for k, v in settings.items():
        if isinstance(v, int | float) and not isinstance(v, bool) and k not in names:
            names[k] = v
    todo = {k: v for k, v in settings.items() if is_formula(v)}
    done: dict[str, Any] = {}
    while todo:
        progressed = False
        for key, text in list(todo.items()):
            where = f"{sources.get(key, 'preset')}: {key}"
            if formula_names(text, where) & set(todo) - {key}:
                continue  # depends on a formula not computed yet
            done[key] = names[key] = evaluate_formula(text, names, where)
            del todo[key]
            progressed = True
        if not progressed:
            raise InputError(f"preset formulas depend on each other in a cycle: {', '.join(todo)}")
    out = {k: done.get(k, v) for k, v in settings.items()}
    env = settings.get("env_kwargs") or {}
    if env:
        out["env_kwargs"] = {
            k: evaluate_formula(v, names, f"{sources.get('env.' + k, 'preset')}: env.{k}")
            if is_formula(v)
            else v
            for k, v in env.items()
        }
    return out
