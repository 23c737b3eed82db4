"""Each learner's settings as one typed, frozen dataclass (CleanRL's `Args`), built from a mapping.

A learner declares `args_class`, a frozen dataclass subclassing `Args`: one field per setting,
named as `hyperparams/*.yml` and `--hp` name it, with its default and a one-line comment. The
field's annotation is its type, `setting(default, rule)` its range, and the class's `check`
what ties several settings together, so the declaration is the documentation and the
validation. `Args.from_mapping(hyperparams, algo)` builds one from a preset merged with `--hp`
(or a run's config.yml), raising `InputError` at the first of:

1. a NaN or an infinity anywhere in a value (nested lists and mappings included);
2. a key that names no setting of the learner;
3. a value not of its field's type: a `float` field takes an int or a float (never a bool or a
   string) and then holds a float; an `int` field only an int (2.5 is not truncated to 2); a
   `bool` field only true or false; a `str` field only a string (`safeio.validate` has the
   rules). Other annotations (`int | None`, lists, mappings) leave it to the field's rule;
4. a value outside its field's rule;
5. the class's `check`.

Building the dataclass directly (`TDArgs(alpha=0.3)`) runs steps 3 to 5 too, so no `Args` holds
a bad value. What depends on the world (an observation scale, a network's size) the learner
checks when it is built.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import MISSING, Field, dataclass, field, fields
from functools import cache
from typing import Any, ClassVar, TypeVar, get_type_hints

from safeio.errors import InputError, did_you_mean
from safeio.validate import Rule, check, matches, shown

MAX_NESTING = 32  # levels of lists and mappings in one hyperparameter's value
# The strict type each plain annotation asks for (step 3 of the module docstring).
TYPE_RULES = {float: Rule("number"), int: Rule("int"), bool: Rule("bool"), str: Rule("str")}
# Ranges shared by several learners.
PROBABILITY = Rule("number", 0.0, 1.0)
POSITIVE = Rule("number", 0.0, low_open=True)
NON_NEGATIVE = Rule("number", 0.0)

FieldRule = Rule | Callable[[Any], bool]
A = TypeVar("A", bound="Args")


def setting(default: Any, rule: FieldRule | None = None, says: str = "") -> Any:
    """A field with its `default` (a list or mapping is copied for each instance) and the `rule`
    its value must follow: a `Rule` (the message describes it: `--hp epsilon=2: must be a number
    in [0, 1]`) or a test of the value. `says` words the message instead, after the value as the
    learner reads it (a float field's as a float: `--hp alpha=3.0: must be in (0, 1]`)."""
    if rule is not None and not isinstance(rule, Rule) and not says:
        raise TypeError("setting(): a test of the value needs `says`, the message's words")
    metadata = {"rule": rule, "says": says}
    if isinstance(default, list | dict):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def pass_through() -> Any:
    """A field for the arguments a learner hands on to a library (SB3's, checked by the class's
    `check`): a mapping, no setting of its own (not in `known` or `defaults`)."""
    return field(default_factory=dict, metadata={"pass_through": True})


def check_finite(hyperparams: Mapping[str, Any]) -> None:
    """NaN and infinities are no one's hyperparameter: refuse them up front (nested lists and
    mappings included) rather than let them poison a table or a network mid-run."""

    def walk(key: str, value: Any, depth: int) -> None:
        if depth > MAX_NESTING:  # also a YAML anchor that contains itself (`&a [*a]`)
            raise InputError(f"--hp {key}: nested more than {MAX_NESTING} levels deep")
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"--hp {key}={value}: must be a finite number")
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{key}.{k}", v, depth + 1)
        elif isinstance(value, list | tuple):
            for v in value:
                walk(key, v, depth + 1)

    for key, value in hyperparams.items():
        walk(key, value, 0)


@cache
def _types(cls: type) -> dict[str, Any]:
    return get_type_hints(cls)


@dataclass(frozen=True)
class Args:
    """Base of every learner's settings (module docstring); it has none of its own."""

    shown_first: ClassVar[tuple[str, ...]] = ()  # listed first in `defaults()` and config.yml

    def __post_init__(self) -> None:
        types = _types(type(self))
        for f in fields(self):  # 3. the types, all of them first
            rule = TYPE_RULES.get(types[f.name])
            if rule is not None:
                check(f"--hp {f.name}", getattr(self, f.name), rule)
        for f in fields(self):  # 4. the ranges
            raw = getattr(self, f.name)
            value = float(raw) if types[f.name] is float else raw
            _check_rule(f, raw, value)
            object.__setattr__(self, f.name, value)
        self.check()  # 5.

    def check(self) -> None:
        """What ties several settings together (a hook: subclasses extend it); InputError."""

    @classmethod
    def settings(cls) -> list[Field]:
        """The fields that are settings: all but a `pass_through` one."""
        return [f for f in fields(cls) if not f.metadata.get("pass_through")]

    @classmethod
    def known(cls) -> set[str]:
        """The keys `from_mapping` accepts: by default the settings' names."""
        return {f.name for f in cls.settings()}

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        """Every setting's default (`Learner.default_hyperparams`), in the fields' order but for
        `shown_first` (the order config.yml lists them in)."""
        values = {f.name: _default(f) for f in cls.settings()}
        first = [name for name in cls.shown_first if name in values]
        return {**{name: values[name] for name in first}, **values}

    @classmethod
    def field_values(cls, hyperparams: Mapping[str, Any]) -> dict[str, Any]:
        """The constructor's arguments for known `hyperparams` (a hook: SB3's adapters gather
        the SB3 arguments into one field)."""
        return dict(hyperparams)

    @classmethod
    def from_mapping(cls: type[A], hyperparams: Mapping[str, Any], algo: str) -> A:
        """The settings of `hyperparams` (preset + `--hp`; missing keys take their defaults),
        checked as the module docstring lists; `algo` names the learner in messages."""
        check_finite(hyperparams)
        known = cls.known()
        unknown = sorted(set(hyperparams) - known)
        if unknown:
            raise InputError(
                f"--hp {unknown[0]}: unknown hyperparameter for --algo {algo}"
                f"{did_you_mean(unknown[0], known)} (known: {', '.join(sorted(known)) or 'none'})"
            )
        return cls(**cls.field_values(hyperparams))


def _default(f: Field) -> Any:
    return f.default_factory() if f.default is MISSING else f.default  # type: ignore[misc]


def _check_rule(f: Field, raw: Any, value: Any) -> None:
    rule, says = f.metadata.get("rule"), f.metadata.get("says", "")
    if rule is None:
        return
    where = f"--hp {f.name}"
    if isinstance(rule, Rule) and not says:
        check(where, raw, rule)
    elif not (matches(value, rule) if isinstance(rule, Rule) else rule(value)):
        raise InputError(f"{where}={shown(value)}: {says}")
