"""Value rules shared by every check of user input: hyperparameters (`agents.base`,
`agents.deep.sb3_args`), world options (`envs.options`) and run files
(`agents.runs.run_config.read_config`).

A `Rule` says what one value may be: its kind (a real bool, an int, a number, a string, a
mapping, a list, anything), an optional closed or open range, a set of choices, and whether None
is allowed. `check(where, value, rule)` raises `InputError("<where>=<value>: must be ...")`.

Strict on purpose: YAML gives `true` for a bool, `3` for an int and `0.5` for a float, so a
bool is never taken as a number (`alpha=true` is not 1.0), a float never as an int
(`max_episode_steps=2.5` is not 2) and a string never as a bool (`"yes"` is not true); numbers
must be finite.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from safeio.errors import InputError

KINDS = ("bool", "int", "number", "str", "mapping", "list", "any")
MAX_INT = 2**63 - 1  # every integer setting fits numpy's int64 (and no sensible one is near)
SHOWN_CHARS = 60  # a longer value is cut in the message (one line, readable)


@dataclass(frozen=True)
class Rule:
    """What one value may be (module docstring)."""

    kind: str = "any"
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    optional: bool = False  # None allowed
    choices: tuple = ()

    def describe(self) -> str:
        """`an integer >= 1`, `a number in (0, 1]`, `one of a, b`, `true or false`..."""
        if self.choices:
            text = "one of " + ", ".join(str(c) for c in self.choices)
        elif self.kind == "bool":
            text = "true or false"
        elif self.kind in ("int", "number"):
            noun = "an integer" if self.kind == "int" else "a number"
            lo, hi = self.low, self.high
            if lo == -math.inf and hi == math.inf:
                text = noun if self.kind == "int" else "a finite number"
            elif hi == math.inf:
                text = f"{noun} {'>' if self.low_open else '>='} {_num(lo)}"
            elif lo == -math.inf:
                text = f"{noun} {'<' if self.high_open else '<='} {_num(hi)}"
            else:
                left, right = "(" if self.low_open else "[", ")" if self.high_open else "]"
                text = f"{noun} in {left}{_num(lo)}, {_num(hi)}{right}"
        elif self.kind == "str":
            text = "a string"
        elif self.kind == "mapping":
            text = "a mapping ({key: value, ...})"
        elif self.kind == "list":
            text = "a list ([a, b, ...])"
        else:
            text = "a value"
        return f"{text}, or null" if self.optional else text


def _num(x: float) -> str:
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return f"{x:g}" if isinstance(x, float) else str(x)


def shown(value: Any) -> str:
    """A value as the user would have typed it in YAML, on one short line."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    text = value if isinstance(value, str) else str(value)
    if not text.isprintable() or len(text) > SHOWN_CHARS:
        text = repr(text)
        if len(text) > SHOWN_CHARS:
            text = text[: SHOWN_CHARS - 3] + "..."
    return text


def is_int(value: Any) -> bool:
    """An integer (numpy's too, for callers in Python), never a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    """An int or a float (numpy's too), never a bool; `matches` also wants it finite."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def matches(value: Any, rule: Rule) -> bool:
    """Whether `value` satisfies `rule`."""
    if value is None:
        return rule.optional or rule.kind == "any" and not rule.choices
    if rule.choices:
        # `in` alone would take True for 1 and 1.0 for 1: the type must match too.
        return any(type(value) is type(c) and value == c for c in rule.choices)
    kind = rule.kind
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "str":
        return isinstance(value, str)
    if kind == "mapping":
        return isinstance(value, Mapping)
    if kind == "list":
        return isinstance(value, list | tuple)
    if kind in ("int", "number"):
        if not (is_int(value) if kind == "int" else is_number(value)):
            return False
        if kind == "int" and abs(value) > MAX_INT:
            return False
        try:  # an int of 400 digits is no float either
            if not math.isfinite(float(value)):
                return False
        except OverflowError:
            return False
        low_ok = value > rule.low if rule.low_open else value >= rule.low
        high_ok = value < rule.high if rule.high_open else value <= rule.high
        return low_ok and high_ok
    return True


def check(where: str, value: Any, rule: Rule) -> Any:
    """`value` if it satisfies `rule`, else `InputError("<where>=<value>: must be ...")`."""
    if not matches(value, rule):
        # "expected one of" for choices, as the learners' own messages say it
        verb = "expected" if rule.choices else "must be"
        wanted = rule.describe()
        beyond = rule.kind == "int" and is_int(value) and abs(value) > MAX_INT
        if beyond and rule.high > MAX_INT:  # the rule's own range would not say why
            wanted += f" (and within +-{MAX_INT})"
        raise InputError(f"{where}={shown(value)}: {verb} {wanted}")
    return value


def rule_of_default(default: Any) -> Rule | None:
    """The type a declared default asks for: a float default takes any finite number (not a
    bool, not a string), an int default only an int, a bool default only a bool, a str default
    only a string. None, lists and mappings: no rule here (the learner checks those itself)."""
    if isinstance(default, bool):
        return Rule("bool")
    if isinstance(default, int):
        return Rule("int")
    if isinstance(default, float):
        return Rule("number")
    if isinstance(default, str):
        return Rule("str")
    return None


def check_against_defaults(prefix: str, values: Mapping[str, Any], defaults: Mapping) -> None:
    """Each of `values` whose key has a default: of the default's type (`rule_of_default`)."""
    for key, value in values.items():
        if key in defaults:
            rule = rule_of_default(defaults[key])
            if rule is not None:
                check(f"{prefix}{key}", value, rule)
