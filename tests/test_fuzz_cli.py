"""Fuzzing the controller's files and every CLI flag (issue 15).

The only outcomes allowed are success or one clean error; tests/fuzzing.py has the settings,
checks and base files."""

from __future__ import annotations

from tests.fuzzing import *  # noqa: F403
from tests.fuzzing import _fresh

pytestmark = pytest.mark.hostile  # noqa: F405


# --- the controller: policy.json and ONNX metadata ----------------------------------------------
def act_or_refuse(policy) -> None:
    for observation in (0, [0, 1], 0.0, [0.1, -0.2, 0.5, 0.5]):
        action = attempt(policy.act, observation, errors=(controller.ControllerError,))
        if action is not REFUSED:
            assert isinstance(action, int | np.ndarray)




@fuzz(300)
@given(st.data())
def test_policy_json_structure(base, tmp_path, data):
    name = data.draw(st.sampled_from(["q-export", "swing-grid-export", "dqn-export"]))
    export = fresh(base[name], tmp_path)
    doc = mutate_document(data, json.loads((export / "policy.json").read_text()))
    (export / "policy.json").write_text(json.dumps(doc))
    policy = attempt(controller.load, export, errors=(controller.ControllerError,))
    if policy is not REFUSED:
        act_or_refuse(policy)


@fuzz(150)
@given(st.data())
def test_onnx_metadata(base, tmp_path, data):
    """A real policy.onnx whose embedded policy.json metadata is mutated (or arbitrary text,
    or missing, or duplicated) and loaded bare."""
    model = onnx.load(base["dqn-export"] / "policy.onnx")
    entries = [e for e in model.metadata_props if e.key == controller.ONNX_METADATA_KEY]
    how = data.draw(st.sampled_from(["document", "document", "text", "missing", "twice"]))
    if how == "document":
        doc = mutate_document(data, json.loads(entries[0].value))
        entries[0].value = json.dumps(doc)
    elif how == "text":
        entries[0].value = data.draw(st.text(max_size=80) | st.sampled_from(YAML_FRAGMENTS))
    elif how == "missing":
        del model.metadata_props[:]
    else:
        extra = model.metadata_props.add()
        extra.key, extra.value = controller.ONNX_METADATA_KEY, data.draw(st.text(max_size=20))
    path = tmp_path / f"policy-{next(_fresh)}.onnx"
    path.write_bytes(model.SerializeToString())
    policy = attempt(controller.load, path, errors=(controller.ControllerError,))
    if policy is not REFUSED:
        act_or_refuse(policy)


def test_bug_controller_int_beyond_float(base, tmp_path):
    export = fresh(base["q-export"], tmp_path)
    doc = json.loads((export / "policy.json").read_text())
    doc["q_table"][0][0] = 10**400
    (export / "policy.json").write_text(json.dumps(doc))
    attempt(controller.load, export, errors=(controller.ControllerError,))


def test_bug_controller_half_range_beyond_float(base, tmp_path):
    export = fresh(base["swing-grid-export"], tmp_path)
    doc = json.loads((export / "policy.json").read_text())
    doc["observation"]["discretization"]["angle"]["half_range"] = 10**400
    (export / "policy.json").write_text(json.dumps(doc))
    attempt(controller.load, export, errors=(controller.ControllerError,))


def test_bug_controller_empty_model_name(base, tmp_path):
    export = fresh(base["dqn-export"], tmp_path)
    doc = json.loads((export / "policy.json").read_text())
    doc["model"] = ""
    (export / "policy.json").write_text(json.dumps(doc))
    with pytest.raises(controller.ControllerError):
        controller.load(export)




# --- every CLI flag -----------------------------------------------------------------------------
PLAUSIBLE = st.one_of(  # values a flag or hyperparameter may well take: successes get covered
    st.integers(0, 9).map(str),
    st.floats(0, 1).map(lambda x: f"{x:.3g}"),
    st.sampled_from(["true", "false", "null", "0.5", "0.99", "1e-3", "greedy", "softmax",
                     "epsilon", "constant", "exponential", "linear", "[8]", "[4, 4]"]),
)  # fmt: skip
FLAG_VALUES = st.one_of(
    PLAUSIBLE,
    st.text(max_size=16),
    st.integers(-(2**70), 2**70).map(str),
    st.sampled_from(["", "-1", "0", "1", "2.5", "nan", "inf", "-inf", "1e999", "true", "null",
                     "[1, 2]", "{a: 1}", "Ｓ", "ß", "\ufeff1", "1\r\n", "-", "--", "=", "x=",
                     "=1", "9" * 30, "0x10", " 1", "1 "]),
)  # fmt: skip
SPECS = ["maze:regular-3x3", "maze:random-7x7", "compound", "swing:rotational",
         "swing:parametric", "maze:", "maze:nope", "swing:", "swing:x", "compound:nope",
         "maze:envs/mazes/regular-3x3.csv", ""]  # fmt: skip


def hp_pair(data, algo: str) -> str:
    """KEY=VALUE: a hyperparameter of `algo`, a world option, a run setting or any key."""
    keys = sorted(ALGOS[algo].known_hyperparams()) if algo in ALGOS else []
    keys += [f"env.{k}" for k in sorted({k for o in WORLD_OPTIONS.values() for k in o})]
    keys += ["n_episodes", "n_timesteps", "eval_every", "stop_at_optimal", "max_seconds",
             "env_kwargs", "env.", ""]  # fmt: skip
    key = data.draw(st.sampled_from(keys) | st.text(max_size=6), label="hp key")
    value = data.draw(FLAG_VALUES | st.sampled_from(YAML_FRAGMENTS), label="hp value")
    if (
        key
        in (
            "n_episodes",
            "n_timesteps",
            "env.max_episode_steps",
            "env.episode_seconds",
            "population",
            "clone_n",
        )
        and value.strip().isdigit()
    ):
        value = str(min(int(value), 20))  # long but valid runs are not the point
    return f"{key}={value}"


def budget_value(data) -> str:
    """A value for --episodes / --timesteps: anything, but a valid budget is small."""
    value = data.draw(FLAG_VALUES, label="budget")
    try:
        number = int(value)
    except ValueError:
        return value
    return str(min(number, 30)) if number > 0 else value


@fuzz(200)
@given(st.data())
def test_train_flags(base, tmp_path, capfd, monkeypatch, data):
    """train.py with up to three flags changed: arbitrary values for each (paths inside a
    scratch directory), repeated or unknown flags; several --hp pairs."""
    work = scratch(tmp_path, monkeypatch)
    algo = data.draw(st.sampled_from(sorted(ALGOS)), label="algo")
    env = data.draw(st.sampled_from(["maze:regular-3x3", "maze:regular-3x3", "compound",
                                     "swing:rotational"]), label="env")  # fmt: skip
    flags: dict[str, list[str]] = {"--algo": [algo], "--env": [env], "--episodes": ["1"],
                                   "--run-dir": [f"run-{next(_fresh)}"]}  # fmt: skip
    if env.startswith("swing"):
        flags["--hp"] = ["env.episode_seconds=1"]
    for _ in range(data.draw(st.integers(0, 3), label="changes")):
        flag = data.draw(st.sampled_from(["--algo", "--env", "--episodes", "--timesteps",
                                          "--seed", "--hp", "--hp", "--preset", "--run-dir",
                                          "--eval-every", "--progress", "--resume", "--bogus",
                                          "-x", "drop"]), label="flag")  # fmt: skip
        if flag == "drop":  # (not the budget: the preset's would be a long, valid run)
            flags.pop(data.draw(st.sampled_from(sorted(set(flags) - {"--episodes"}))), None)
        elif flag == "--progress":
            flags[flag] = []
        elif flag == "--hp":
            flags.setdefault("--hp", []).append(hp_pair(data, algo))
        elif flag in ("--episodes", "--timesteps"):
            flags[flag] = [budget_value(data)]
        elif flag == "--env":
            flags[flag] = [data.draw(st.sampled_from(SPECS) | FLAG_VALUES)]
        elif flag in ("--run-dir", "--resume"):
            flags[flag] = [scratch_path(data, work, base)]
        else:
            flags[flag] = [data.draw(FLAG_VALUES)]
    argv = [token for flag, values in flags.items() for token in (flag, *values)]
    before = set(work.rglob("config.yml"))
    code, _, _ = cli(train.main, argv, capfd)
    if code == 2:  # nothing half-written: no new run directory
        assert set(work.rglob("config.yml")) == before, argv


def scratch(tmp_path: Path, monkeypatch) -> Path:
    """A new empty working directory for one example, made the current directory (a CLI's
    default run directories, relative paths and outputs land in it)."""
    work = tmp_path / f"work-{next(_fresh)}"
    work.mkdir()
    monkeypatch.chdir(work)
    return work


def scratch_path(data, root: Path, runs: dict) -> str:
    """A path inside the scratch directory `root`: arbitrary names, nested, an existing file,
    an existing non-empty directory, or a copy of a real run."""
    kind = data.draw(st.sampled_from(["name", "name", "nested", "file", "full", "run"]))
    if kind == "file":
        (root / "a-file").write_text("x")
        return "a-file"
    if kind == "full":
        (root / "full").mkdir(exist_ok=True)
        (root / "full" / "x").write_text("x")
        return "full"
    if kind == "run":
        return fresh(runs[data.draw(st.sampled_from(["q", "es"]))], root).name
    parts = data.draw(st.lists(st.text(max_size=12).filter(lambda s: "/" not in s
                                                           and s not in (".", "..")),
                               min_size=1, max_size=3 if kind == "nested" else 1))  # fmt: skip
    return "/".join(parts)


@fuzz(200)
@given(st.data())
def test_evaluate_flags(base, tmp_path, capfd, monkeypatch, data):
    """evaluate.py in each of its modes, with flags added or changed to arbitrary values."""
    work = scratch(tmp_path, monkeypatch)
    run = fresh(base[data.draw(st.sampled_from(["q", "es", "swing-grid"]))], work).name
    mode = data.draw(st.sampled_from(["score", "json", "optimum", "compare", "export"]))
    argv = {
        "score": [run],
        "json": [run, "--json"],
        "optimum": ["--optimum", "--env", data.draw(st.sampled_from(SPECS[:6]))],
        "compare": ["--compare", run, fresh(base["es"], work).name],
        "export": [run, "--export", f"export-{next(_fresh)}"],
    }[mode]
    for _ in range(data.draw(st.integers(1, 3), label="changes")):
        flag = data.draw(st.sampled_from(["--json", "--optimum", "--env", "--compare", "--plot",
                                          "--render", "--export", "--best", "--format",
                                          "positional", "--bogus"]), label="flag")  # fmt: skip
        if flag in ("--json", "--optimum", "--best"):
            argv.append(flag)
        elif flag == "--env":
            argv += [flag, data.draw(st.sampled_from(SPECS) | FLAG_VALUES)]
        elif flag == "--format":
            argv += [flag, data.draw(st.sampled_from(["json", "onnx"]) | FLAG_VALUES)]
        elif flag in ("--plot", "--render"):
            suffix = data.draw(st.sampled_from([".png", ".gif", ".PNG", "", ".txt", "/"]))
            argv += [flag, scratch_path(data, work, base) + suffix]
        elif flag in ("--export", "--compare", "positional"):
            argv += ([] if flag == "positional" else [flag]) + [scratch_path(data, work, base)]
        else:
            argv += [flag, data.draw(FLAG_VALUES)]
    cli(evaluate.main, argv, capfd)
