"""What a run is: its configuration (`RunConfig`, which `config.yml` holds field for field),
resolved from the world's preset plus overrides (`resolve_config`, what `train.py --algo ...`
runs), read back and checked from a run directory (`read_config`), and new run directories.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import envs
from agents import ALGOS
from agents.base import Budget
from agents.runs.presets import evaluate_formulas, matching_entries, read_presets, resolve_preset
from safeio.errors import InputError, did_you_mean
from safeio.reading import check_regular, read_yaml
from safeio.validate import Rule, check, shown

CONFIG_FILE = "config.yml"
EVAL_FILE = "eval.json"
MAX_RUN_DIRS = 100_000  # base, base-1, ... base-99999
MAX_CONFIG_BYTES = 1 << 20
# Preset keys that configure the run rather than the learner.
RUN_KEYS = (
    "n_episodes", "n_timesteps", "eval_every", "stop_at_optimal", "max_seconds", "env_kwargs",
)  # fmt: skip
DEFAULT_EVAL_EVERY = 1000
# The world's evaluation cadence, the same for every learner (hyperparams/cadence.yml).
CADENCE_FILE = "cadence"


@dataclass(frozen=True)
class RunConfig:
    """Everything that decides a run, as `config.yml` holds it (field for field, in order)."""

    algo: str
    env: str
    env_kwargs: dict
    seed: int
    budget: Budget
    eval_every: int
    stop_at_optimal: bool
    max_seconds: float | None
    hyperparams: dict  # every setting of the learner, its defaults included
    # Which preset entry (or --hp) chose each setting, and the world's properties the entries
    # matched on (agents/runs/presets.py).
    preset: dict = field(default_factory=dict)
    # A world that draws its maze (`mazes:`): its training and test seeds, as it resolved
    # them (`MazesEnv.split`); empty for every other world.
    split: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """The `config.yml` document."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["budget"] = {key: getattr(self.budget, key) for key in Budget.KEYS}
        if not d["split"]:
            del d["split"]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        """From a `config.yml` document that `agents.runs.run_config.read_config` has checked."""
        return cls(**{**d, "budget": Budget(**d["budget"])})

    @classmethod
    def defaults(
        cls,
        algo: str,
        env: str,
        *,
        seed: int = 0,
        hp: dict | None = None,
        budget: Budget | None = None,
        eval_every: int = DEFAULT_EVAL_EVERY,
    ) -> RunConfig:
        """`algo` with its own defaults plus `hp` on `env` (no preset: what `ALGOS[algo](env,
        hp, seed)` builds), checked."""
        if algo not in ALGOS:
            raise InputError(
            f"--algo {algo}: unknown{did_you_mean(algo, ALGOS)} (known: {', '.join(sorted(ALGOS))})"
        )
        ALGOS[algo].check_hyperparams(hp or {})
        return cls(algo, env, {}, seed, budget or Budget(), eval_every, False, None,
                   {**ALGOS[algo].default_hyperparams, **(hp or {})})  # fmt: skip

    def replace(self, **changes) -> RunConfig:
        return dataclasses.replace(self, **changes)


def check_positive(pairs) -> None:
    """Each (flag, value) given (not None) must be a positive integer."""
    for name, value in pairs:
        if value is not None and (not isinstance(value, int) or value < 1):
            raise InputError(f"{name} {value}: must be a positive integer")


def resolve_config(
    algo: str,
    env: str | None = None,
    *,
    seed: int | None = None,
    hp: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    preset: str | None = None,
    episodes: int | None = None,
    timesteps: int | None = None,
    eval_every: int | None = None,
) -> RunConfig:
    """The world's preset of `hyperparams/<algo>.yml` (plus the named `preset`), then `hp` and
    `env_kwargs` over it, formulas computed, every value checked: what `train.py --algo ALGO
    --env ENV ...` runs. The budget is `episodes`/`timesteps` if given, else the preset's."""
    if algo is None:
        raise InputError("--algo is required (or --resume RUN_DIR)")
    if algo not in ALGOS:
        raise InputError(
            f"--algo {algo}: unknown{did_you_mean(algo, ALGOS)} (known: {', '.join(sorted(ALGOS))})"
        )
    seed = 0 if seed is None else seed
    env = envs.DEFAULT_ENV if env is None else env
    if not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise InputError(f"--seed {seed}: must be an integer from 0 to 2**32 - 1")
    settings, sources, properties = resolve_settings(
        algo, env, {**(hp or {}), "env_kwargs": env_kwargs or {}}, episodes, preset
    )
    hyperparams = {k: v for k, v in settings.items() if k not in RUN_KEYS}
    if episodes is None and timesteps is None:
        episodes, timesteps = settings.get("n_episodes"), settings.get("n_timesteps")
    else:
        sources.update({"n_episodes": "--episodes"} if episodes is not None else {})
        sources.update({"n_timesteps": "--timesteps"} if timesteps is not None else {})
    check_positive(
        (("--episodes", episodes), ("--timesteps", timesteps), ("--eval-every", eval_every))
    )
    if eval_every is not None:
        sources["eval_every"] = "--eval-every"
    eval_every = eval_every or settings["eval_every"]
    if not isinstance(eval_every, int) or eval_every < 1:
        raise InputError(f"eval_every {eval_every}: must be a positive integer")
    max_seconds = settings.get("max_seconds")
    if max_seconds is not None and (not isinstance(max_seconds, int | float) or max_seconds <= 0):
        raise InputError(f"--hp max_seconds={max_seconds}: must be a positive number of seconds")
    ALGOS[algo].check_hyperparams(hyperparams)
    return RunConfig(
        algo=algo,
        env=env,
        env_kwargs=settings.get("env_kwargs", {}),
        seed=seed,
        budget=Budget(episodes=episodes, timesteps=timesteps),
        eval_every=int(eval_every),
        stop_at_optimal=bool(settings.get("stop_at_optimal", False)),
        max_seconds=max_seconds,
        hyperparams={**ALGOS[algo].default_hyperparams, **hyperparams},
        preset={"name": preset, "sources": sources, "world": properties},
    )


def load_preset(
    algo: str, env_spec: str, episodes: int | None = None, name: str | None = None
) -> dict[str, Any]:
    """The preset of `hyperparams/<algo>.yml` for a world, formulas computed (`agents.runs.presets`:
    `default`, the world's kind, the rules its properties match, the exact spec, the named
    preset). `episodes` stands for `n_episodes` in the formulas (the preset's own if None)."""
    settings, _, _ = resolve_settings(algo, env_spec, {}, episodes, name)
    return settings


def resolve_settings(
    algo: str,
    env_spec: str,
    overrides: dict[str, Any],
    episodes: int | None = None,
    name: str | None = None,
) -> tuple[dict[str, Any], dict[str, str], dict[str, int]]:
    """Preset + `overrides` (`--hp`, world options under `env_kwargs`), formulas computed:
    (settings, {setting: the preset entry or `--hp` that set it}, the world's properties)."""
    properties = envs.world_properties(env_spec)
    preset, sources = resolve_preset(algo, env_spec, properties, name)
    settings = {**preset, **{k: v for k, v in overrides.items() if k != "env_kwargs"}}
    sources.update({k: "--hp" for k in overrides if k != "env_kwargs"})
    env_over = overrides.get("env_kwargs") or {}
    if env_over or "env_kwargs" in preset:
        settings["env_kwargs"] = {**preset.get("env_kwargs", {}), **env_over}
    sources.update({f"env.{k}": "--hp" for k in env_over})
    if episodes is not None:
        settings["n_episodes"] = episodes
    if settings.get("eval_every") is None:  # none set, or null: "the default"
        settings["eval_every"], sources["eval_every"] = world_cadence(env_spec, properties)
    settings = evaluate_formulas(settings, properties, sources)
    given = ("n_episodes",) if episodes is not None else ()  # --episodes: train.py checks it
    check_run_settings(algo, settings, sources, skip=given)
    return settings, sources, properties


def world_cadence(env_spec: str, properties: dict[str, int]) -> tuple[Any, str]:
    """The world's `eval_every` (a number or a formula) from hyperparams/cadence.yml, and the
    entry that set it (`cadence.yml: maze`): the cadence every learner evaluates at on this
    world unless `--eval-freq`, `--hp eval_every=` or a named preset sets one."""
    presets, source = read_presets(CADENCE_FILE)
    value, key = DEFAULT_EVAL_EVERY, "default"
    for key_, entry in matching_entries(presets, env_spec, properties, source):
        if "eval_every" in entry:
            value, key = entry["eval_every"], key_
    return value, f"{CADENCE_FILE}.yml: {key}"


# The run settings of a preset or `--hp` (RUN_KEYS), and what each may hold: 0 is not "the
# default" (null is), a string is not true.
RUN_RULES = {
    "n_episodes": Rule("int", 1, optional=True),
    "n_timesteps": Rule("int", 1, optional=True),
    "eval_every": Rule("int", 1, optional=True),
    "stop_at_optimal": Rule("bool"),
    "max_seconds": Rule("number", 0.0, low_open=True, optional=True),
    "env_kwargs": Rule("mapping"),
}


def check_run_settings(
    algo: str, settings: dict[str, Any], sources: dict[str, str], skip: tuple = ()
) -> None:
    """Each run setting by its rule (`RUN_RULES`), named by where it came from."""
    for key, rule in RUN_RULES.items():
        if key in settings and key not in skip:
            source = sources.get(key, "preset")
            where = "--hp " if source == "--hp" else f"hyperparams/{algo}.yml entry {source!r}: "
            if source.startswith(f"{CADENCE_FILE}.yml: "):
                where = f"hyperparams/{source} "
            check(f"{where}{key}", settings[key], rule)


def new_run_dir(base: Path) -> Path:
    """`base`, or `base-1`, `base-2`... the first that does not exist yet, made here. The
    making is the test (`mkdir` fails if another process made it first, even in the same
    microsecond), so two runs choosing at once get different directories."""
    try:
        base.parent.mkdir(parents=True, exist_ok=True)
        for n in range(MAX_RUN_DIRS):
            candidate = base if n == 0 else base.with_name(f"{base.name}-{n}")
            try:
                candidate.mkdir(exist_ok=False)
            except FileExistsError:
                continue
            return candidate
    except OSError as exc:
        raise InputError(f"{base.parent}: cannot make a run directory ({exc.strerror})") from None
    raise InputError(f"{base}: {MAX_RUN_DIRS} run directories of this name already; pass --run-dir")


def read_config(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / CONFIG_FILE
    if not Path(run_dir).is_dir():
        raise InputError(f"{run_dir}: no such run directory")
    check_regular(path, missing="missing (not a run directory?)")
    config = read_yaml(path, MAX_CONFIG_BYTES, "corrupt config")
    if not isinstance(config, dict) or not {"algo", "env", "seed"} <= set(config):
        raise InputError(f"{path}: corrupt config (needs algo, env, seed)")
    check_config(config, path)
    return config


# The fields `train.resolve` writes into config.yml, and what each may hold.
CONFIG_RULES = {
    "algo": Rule("str"),
    "env": Rule("str"),
    "env_kwargs": Rule("mapping"),
    "seed": Rule("int", 0, 2**32 - 1),
    "budget": Rule("mapping"),
    "eval_every": Rule("int", 1),
    "stop_at_optimal": Rule("bool"),
    "max_seconds": Rule("number", 0.0, low_open=True, optional=True),
    "hyperparams": Rule("mapping"),
    "preset": Rule("mapping"),
    "split": Rule("mapping"),
}
BUDGET_RULE = Rule("int", 1, optional=True)


def check_config(config: dict, path: Path) -> None:
    """config.yml's fields: only those `train.resolve` writes, each of its type; a wrong one
    is an InputError naming the file and the field."""
    from agents import ALGOS

    unknown = sorted(str(k) for k in set(config) - set(CONFIG_RULES))
    if unknown:
        raise InputError(
            f"{path}: unknown field {shown(unknown[0])} (known: {', '.join(CONFIG_RULES)})"
        )
    for key, value in config.items():
        check(f"{path}: {key}", value, CONFIG_RULES[key])
    if config["algo"] not in ALGOS:
        raise InputError(
            f"{path}: unknown algo {shown(config['algo'])} (known: {', '.join(ALGOS)})"
        )
    for key in ("env_kwargs", "hyperparams"):
        for name in config.get(key) or {}:
            if not isinstance(name, str):
                raise InputError(f"{path}: {key}: the key {shown(name)} is not a string")
    budget = config.get("budget") or {}
    extra = sorted(str(k) for k in set(budget) - set(Budget.KEYS))
    if extra:
        raise InputError(
            f"{path}: budget: unknown field {shown(extra[0])} (known: {', '.join(Budget.KEYS)})"
        )
    for key, value in budget.items():
        check(f"{path}: budget.{key}", value, BUDGET_RULE)
    if "hyperparams" in config:  # by the learner's own check, named by the file
        try:
            ALGOS[config["algo"]].check_hyperparams(config["hyperparams"])
        except InputError as exc:
            raise InputError(f"{path}: hyperparams: {str(exc).removeprefix('--hp ')}") from None
