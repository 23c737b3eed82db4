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
   the above), e.g. `seed-constant`, the seeds' own constant settings, for the reproduction
   tables. A name entry may hold world-kind sub-entries (`maze:`, `swing:`...) that apply on
   that kind only.

A value may be a formula, a string starting with `=`: `n_episodes: =max(500, 4 * starts)`,
`epsilon_decay: =0.8 * n_episodes`. A formula reads the world's properties and the other
settings' numeric values (`n_episodes` is the run's episode budget, `--episodes` included), with
`+ - * / // **`, `min`, `max`, `round`, `int`, `sqrt`, `log`, `ceil`. It is evaluated over a
parsed syntax tree, never by `eval`: a preset file is data.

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

from envs.errors import InputError

HYPERPARAMS_DIR = Path(__file__).resolve().parent.parent / "hyperparams"
KINDS = ("maze", "compound", "swing")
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
        presets = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not a YAML preset file ({exc.__class__.__name__})") from None
    if not isinstance(presets, dict) or not all(
        isinstance(v, dict) or v is None for v in presets.values()
    ):
        raise InputError(f"{path}: expected entries of key: value settings")
    return {str(k): v or {} for k, v in presets.items()}, str(path)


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
                f"--preset {name}: not in {source} (named presets: {', '.join(names) or 'none'})"
            )
        own = {k: v for k, v in presets[name].items() if k not in KINDS}
        entries.append((name, own))
        if isinstance(presets[name].get(kind), dict):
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


def evaluate_formula(text: str, names: dict[str, float], where: str) -> float | int:
    """The value of `=<expression>` over `names`, computed from its syntax tree."""
    body = text[1:].strip()
    if len(body) > MAX_FORMULA:
        raise InputError(f"{where}: formula longer than {MAX_FORMULA} characters")
    try:
        tree = ast.parse(body, mode="eval")
    except SyntaxError:
        raise InputError(f"{where}: cannot read formula {text!r}") from None

    def value(node: ast.AST) -> float:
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
            if isinstance(node.op, ast.Pow) and abs(right) > 64:
                raise InputError(f"{where}: exponent too large in {text!r}")
            return BINARY[type(node.op)](left, right)
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in FUNCTIONS
            and not node.keywords
        ):
            return FUNCTIONS[node.func.id](*(value(a) for a in node.args))
        raise InputError(
            f"{where}: {text!r} may use numbers, names, + - * / // ** and "
            f"{', '.join(FUNCTIONS)} only"
        )

    try:
        result = value(tree.body)
    except (ZeroDivisionError, OverflowError, ValueError, TypeError) as exc:
        raise InputError(f"{where}: cannot compute {text!r} ({exc})") from None
    if isinstance(result, float):
        if not math.isfinite(result):
            raise InputError(f"{where}: {text!r} is not finite")
        if result.is_integer() and abs(result) < 2**53:
            return int(result)
    return result


def evaluate_formulas(
    settings: dict[str, Any], names: dict[str, float], sources: dict[str, str]
) -> dict[str, Any]:
    """`settings` with every formula replaced by its value (`env_kwargs` values included).
    A formula may read another setting's numeric value, formula or not; a cycle is an error."""
    names = dict(names)
    for k, v in settings.items():
        if isinstance(v, int | float) and not isinstance(v, bool) and k not in names:
            names[k] = v
    todo = {k: v for k, v in settings.items() if is_formula(v)}
    env = dict(settings.get("env_kwargs") or {})
    todo.update({f"env.{k}": v for k, v in env.items() if is_formula(v)})
    done: dict[str, Any] = {}
    while todo:
        progressed = False
        for key, text in list(todo.items()):
            where = f"{sources.get(key, 'preset')}: {key}"
            try:
                tree_names = {n.id for n in ast.walk(ast.parse(text[1:].strip(), mode="eval"))
                              if isinstance(n, ast.Name)} - set(FUNCTIONS)  # fmt: skip
            except SyntaxError:
                raise InputError(f"{where}: cannot read formula {text!r}") from None
            if tree_names & set(todo) - {key}:
                continue  # depends on a formula not computed yet
            done[key] = evaluate_formula(text, names, where)
            names[key.removeprefix("env.")] = done[key]
            del todo[key]
            progressed = True
        if not progressed:
            raise InputError(f"preset formulas depend on each other in a cycle: {', '.join(todo)}")
    out = {k: done.get(k, v) for k, v in settings.items()}
    if env:
        out["env_kwargs"] = {k: done.get(f"env.{k}", v) for k, v in env.items()}
    return out
