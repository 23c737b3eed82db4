"""Export a trained policy for a robot controller: `evaluate.py RUN_DIR --export DIR`.

Writes what `swingmaze_controller.load` reads (its docstring and README describe the files):

- tabular learners and planners (`--format json`, their default): `policy.json` with the Q-table
  and the greedy action per state, and `qtable.csv` of the same table for spreadsheets;
- DQN, PPO and evolved nets (`--format onnx`, their default): `policy.onnx`, the deterministic
  policy as one graph from the world's raw observation to the action (SB3's export guide: wrap
  the policy, opset 17), with `policy.json` beside it describing the world, the observation and
  the actions. A Q-table may be exported as ONNX too (a lookup graph). An image world's policy
  (`mazes:`) takes the image [batch, channels, rows, cols]; a value-propagation extractor is
  traced with all its rounds (`exhaustive`), which gives the eager result.

Every file is built in memory first and then written atomically, so a failed export leaves
nothing half-written.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import re
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import envs
from agents.base import Learner
from agents.deep.value_propagation import ValuePropagation
from agents.tabular.learners import QTableAgent
from envs.evaluation import declared, finite_world
from envs.render import grid_ansi
from safeio import atomic
from safeio.errors import InputError
from swingmaze_controller import (
    FORMAT,
    ONNX_INPUT,
    ONNX_METADATA_KEY,
    ONNX_OUTPUT,
    POLICY_FILE,
    VERSION,
)

FORMATS = ("json", "onnx")
ONNX_FILE = "policy.onnx"
CSV_FILE = "qtable.csv"
OPSET = 17
# An image world's channels (envs/maze_family.py: WALL, GOAL, AGENT), unless it declares its own.
IMAGE_CHANNELS = ("wall", "goal", "agent")


def check_folder_path(out_dir: Path) -> None:
    """`out_dir` can be made: it is a directory if it exists, and the nearest part of it that
    exists is a directory (not a regular file, under which mkdir fails with NotADirectoryError)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--export {out_dir}: exists and is not a directory")
    for parent in out_dir.parents:
        try:
            if not parent.exists():
                continue
        except OSError:
            continue
        if not parent.is_dir():
            raise InputError(f"--export {out_dir}: {parent} is not a directory")
        return


def export_run(config: dict, env: gym.Env, learner: Learner, out_dir: Path, fmt: str | None):
    """Write the run's policy into `out_dir`; returns the paths written."""
    out_dir = Path(out_dir)
    check_folder_path(out_dir)  # before any work
    if getattr(learner, "plays_any_maze", False):  # the maze planner: its log_p, any size
        from agents.tabular.maze_planner import export_meta

        return write_files(out_dir, {POLICY_FILE: dump_json(export_meta(config, learner, fmt))})
    tabular = isinstance(learner, QTableAgent)
    fmt = fmt or ("json" if tabular else "onnx")
    if fmt not in FORMATS:
        raise InputError(f"--format {fmt}: expected one of {', '.join(FORMATS)}")
    if fmt == "json" and not tabular:
        raise InputError(f"--format json: a {config['algo']} policy is a network; use onnx")
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "kind": "table" if fmt == "json" else "onnx",
        "algo": config["algo"],
        "seed": int(config["seed"]),
        "world": world_description(config, env),
        "observation": observation_description(env, getattr(learner, "obs_kind", None)),
        "actions": list(env.unwrapped.action_names),  # the world class declares them
    }
    files: dict[str, bytes] = {}
    if fmt == "json":
        n = env.observation_space.n
        greedy = np.asarray(learner.policy()(np.arange(n)), dtype=np.int64)
        meta["q_table"] = learner.Q.tolist()  # floats round-trip exactly through JSON
        meta["greedy_action"] = greedy.tolist()
        files[CSV_FILE] = qtable_csv(meta).encode()
    else:
        onnx_bytes = onnx_graph(policy_module(learner, env), env, meta)
        meta["model"] = ONNX_FILE
        meta["sha256"] = hashlib.sha256(onnx_bytes).hexdigest()
        meta["onnx"] = {"input": ONNX_INPUT, "output": ONNX_OUTPUT, "opset": OPSET}
        files[ONNX_FILE] = onnx_bytes
    files[POLICY_FILE] = dump_json(meta).encode()
    return write_files(out_dir, files)


def write_files(out_dir: Path, files: dict[str, bytes | str]) -> list[Path]:
    """Each file atomically, in order (policy.json last: it vouches for the others)."""
    out_dir = Path(out_dir)
    check_folder_path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--export {out_dir}: cannot make it ({exc.strerror})") from None
    written = []
    for name, data in files.items():
        atomic.write_bytes(out_dir / name, data.encode() if isinstance(data, str) else data)
        written.append(out_dir / name)
    return written


def dump_json(meta: dict) -> str:
    """Indented JSON with each innermost array of numbers on one line (a table row per line)."""
    text = json.dumps(meta, indent=1)
    return (
        re.sub(r"\[\s+([^\[\]{}\"]*?)\s+\]", lambda m: "[" + " ".join(m[1].split()) + "]", text)
        + "\n"
    )


# --- what the robot needs to know about the world -----------------------------------------------
def world_description(config: dict, env: gym.Env) -> dict:
    description = {
        "env": config["env"],
        "family": declared(env, "family"),
        "env_kwargs": {
            k: v
            for k, v in (config.get("env_kwargs") or {}).items()
            if k not in envs.TRAINING_ONLY_OPTIONS
        },
    }
    world = finite_world(env)
    if world is not None:
        description["layout"] = grid_ansi(world.grid).splitlines()
        description["states"] = np.asarray(world.model.cells).tolist()
    return description


SWING_RAW = ("angle (rad)", "angular_velocity (rad/s)")  # what a swing discretization reads


def observation_description(env: gym.Env, encoding: str | None) -> dict:
    obs = _observation_description(env, encoding)
    flight = getattr(env.unwrapped, "_in_flight", None)
    if flight is not None:  # the swing's commands in flight, which the controller keeps itself
        obs["in_flight"] = in_flight_description(env.unwrapped, flight)
        if obs["type"] == "box" and flight.kind == "history":  # the shape counts them already
            obs["quantities"] = obs["quantities"] + [
                f"command[t-{flight.k - i}]" for i in range(flight.k)
            ]
            obs["units"] = obs["units"] + ["action / (n_actions - 1)"] * flight.k
    robot = getattr(env.unwrapped, "robot", None)
    if getattr(robot, "self_start_s", 0.0):  # the swing's self-start, replayed by the controller
        from envs.swing.robot import starts_at_rest  # as the judged world, exploring starts off

        if starts_at_rest(env.unwrapped):
            obs["start"] = self_start_description(env.unwrapped, robot.self_start_s)
    return obs


def self_start_description(world, seconds: float) -> dict:
    """The self-start's commands as swingmaze_controller's memory.SelfStart replays them."""
    from envs.swing.robot import self_start_actions

    actions = self_start_actions(seconds, world.decision_dt, world._omega0)
    half = actions.index(0) if 0 in actions else len(actions)
    return {"kind": "resonant", "seconds": seconds, "decisions": len(actions), "half_period": half}


def in_flight_description(world, flight) -> dict:
    """How the swingmaze_controller keeps the commands in flight (its memory.py)."""
    delay = flight.delay_s  # a drawn delay's middle: the deployment may tell the robot's own
    hold = {"hold": True, "landing": flight.nominal_landing} if world.hold_until_change else {}
    if flight.kind == "predicted":
        return {"kind": "predicted", "delay_s": delay, "shift": flight.nominal_shift, **hold}
    return {"kind": "history", "commands": flight.k, "delay_s": delay, **hold}


def _observation_description(env: gym.Env, encoding: str | None) -> dict:
    space = env.observation_space
    world = env.unwrapped
    if getattr(world, "image_observation", False):
        return image_description(world, space)
    if isinstance(space, gym.spaces.Box):
        posture = list(world.posture_names)
        units = ["0 (seated, lowered) to 1 (extended, raised)"] * len(posture)
        if getattr(world, "observation", "box") == "harmonics":
            return {
                "type": "box",
                "shape": [int(space.shape[0])],
                "quantities": ["cos_phase", "sin_phase", "cos_2phase", "sin_2phase", *posture],
                "units": ["1"] * 4 + units,
                "low": space.low.tolist(),
                "high": space.high.tolist(),
                "features": {"kind": "harmonics", **phase_rule(world)},
                "description": (
                    "the harmonics of the phase atan2(angle - centres[posture], rate / omega) "
                    "and the posture; or give the raw [angle, angular_velocity, *posture]"
                ),
            }
        return {
            "type": "box",
            "shape": [int(space.shape[0])],
            "quantities": ["angle", "angular_velocity", *posture],
            "units": ["rad", "rad/s", *units],
            "low": space.low.tolist(),
            "high": space.high.tolist(),
        }
    obs = {"type": "discrete", "n": int(space.n)}
    if finite_world(env) is not None:
        obs["description"] = "the agent's cell as a state index; world.states[s] is its [row, col]"
        if encoding is not None:
            obs["encoding"] = encoding
        return obs
    from envs.swing import DISCRETE_STATES, small_oscillation_omega

    quantities = list(SWING_RAW)
    if world.observation == "phase":
        obs["discretization"] = {"kind": "phase", "bins": world.phase_bins, **phase_rule(world)}
        obs["description"] = (
            "state index (phase bin * postures + posture); or give the raw [angle, "
            "angular_velocity, *posture] to discretize"
        )
        return obs
    if world.grid is None:
        obs["labels"] = list(DISCRETE_STATES)
        obs["discretization"] = {"kind": "signs", "quantities": quantities}
    else:
        n_angle, n_velocity = world.grid
        obs["discretization"] = {
            "kind": "grid",
            "quantities": quantities,
            "angle": {"half_range": world.grid_angle, "bins": n_angle},
            "angular_velocity": {
                "half_range": world.grid_angle * small_oscillation_omega(),
                "bins": n_velocity,
            },
        }
    obs["description"] = "state index; or give the raw [angle, angular_velocity] to discretize"
    return obs


def phase_rule(world) -> dict:
    """How the swing's phase observations read a raw [angle, angular_velocity, *posture]
    vector: the small-oscillation omega, the centre of each posture, and the posture from the
    raw vector's posture entries (scaled 0 to 1) by the env's own weights (the lean says
    extended, the lift raised)."""
    from envs.swing import small_oscillation_omega
    from envs.swing.observing import PHASE_POSTURE_WEIGHTS

    names = list(world.posture_names)
    return {
        "quantities": [*SWING_RAW, *(f"{name} (0 to 1)" for name in names)],
        "omega": small_oscillation_omega(),
        "centres": list(world.phase_centres),
        "posture": [
            {"index": 2 + names.index(name), "threshold": 0.5, "weight": weight}
            for name, weight in PHASE_POSTURE_WEIGHTS[world.mode].items()
        ],
    }


def image_description(world, space: gym.spaces.Box) -> dict:
    """An image world's observation (`mazes:`): float32 [channels, rows, cols], 0 or 1."""
    channels = list(getattr(world, "image_channels", IMAGE_CHANNELS))
    shape = [int(n) for n in space.shape]
    if len(shape) != 3 or shape[0] != len(channels):
        raise InputError(
            f"--export: an image observation of shape {shape}; expected [{len(channels)}, rows, "
            f"cols] ({', '.join(channels)})"
        )
    view = getattr(world, "view", None)
    seen = (
        f"a {view} x {view} window centred on the agent (outside the grid reads as wall)"
        if view
        else "the whole maze"
    )
    return {
        "type": "image",
        "shape": shape,
        "channels": channels,
        "view": view,
        "low": float(np.min(space.low)),
        "high": float(np.max(space.high)),
        "description": (
            f"float32 [channel, row, col] image of {seen}, as the world's step returns it: each "
            f"channel ({', '.join(channels)}) is 1 where its object is, else 0"
        ),
    }


def qtable_csv(meta: dict) -> str:
    buffer = io.StringIO()
    out = csv.writer(buffer, lineterminator="\n")
    states = meta["world"].get("states")
    labels = meta["observation"].get("labels")
    where = ["row", "col"] if states else (["label"] if labels else [])
    out.writerow(["state", *where, *(f"Q({a})" for a in meta["actions"]), "greedy"])
    for s, (row, greedy) in enumerate(zip(meta["q_table"], meta["greedy_action"], strict=True)):
        place = states[s] if states else ([labels[s]] if labels else [])
        out.writerow([s, *place, *(repr(v) for v in row), meta["actions"][greedy]])
    return buffer.getvalue()


# --- networks as ONNX ----------------------------------------------------------------------------
def policy_module(learner: Learner, env: gym.Env):
    """A torch module from raw observations (float32, [batch, obs_size], an image world's
    [batch, channels, rows, cols]) to int64 actions."""
    if isinstance(learner, QTableAgent):
        greedy = np.asarray(learner.policy()(np.arange(learner.n_states)), dtype=np.int64)
        return _Lookup(torch.as_tensor(greedy))
    torch_policy = getattr(learner, "torch_policy", None)
    if torch_policy is not None:  # evolved nets build their own
        return torch_policy()
    model = getattr(learner, "model", None)
    if model is None or not hasattr(model, "policy"):
        raise InputError(f"--export: cannot export a {learner.algo} policy")
    world = finite_world(env)
    table = None
    if world is not None and learner.obs_kind != "onehot":
        from envs.observations import encode

        states = np.arange(env.observation_space.n)
        table = torch.as_tensor(encode(world, states, learner.obs_kind))
    return _SB3Policy(model.policy, table, discrete=world is not None)


class _Lookup(torch.nn.Module):
    """A table's greedy action per state index."""

    def __init__(self, greedy: torch.Tensor):
        super().__init__()
        self.register_buffer("greedy", greedy)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.greedy[obs[:, 0].long()]


class _SB3Policy(torch.nn.Module):
    """SB3's deterministic policy after the maze encoding: a lookup of the encoded state (for
    one-hot, SB3 encodes the index itself). Other worlds (the swing's vector, an image world's
    image) go to SB3's policy as they are."""

    def __init__(self, policy, table: torch.Tensor | None, discrete: bool):
        super().__init__()
        self.policy = policy.eval()
        self.discrete = discrete
        self.register_buffer("table", table)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if self.table is not None:
            obs = self.table[obs[:, 0].long()]
        elif self.discrete:
            obs = obs[:, 0]
        return self.policy._predict(obs, deterministic=True).reshape(-1).long()


def onnx_graph(module, env: gym.Env, meta: dict) -> bytes:
    """The module traced to ONNX (dynamic batch), checked, with `meta` embedded."""
    import onnx

    space = env.observation_space
    shape = (1,) if isinstance(space, gym.spaces.Discrete) else tuple(space.shape)
    example = torch.zeros((2, *shape), dtype=torch.float32)  # the batch axis is dynamic
    buffer = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad(), exhaustive(module):
        # The TorchScript exporter: the dynamo one needs onnxscript, which we do not ship.
        warnings.simplefilter("ignore")
        torch.onnx.export(
            module.eval(),
            (example,),
            buffer,
            input_names=[ONNX_INPUT],
            output_names=[ONNX_OUTPUT],
            dynamic_axes={ONNX_INPUT: {0: "batch"}, ONNX_OUTPUT: {0: "batch"}},
            opset_version=OPSET,
            dynamo=False,
        )
    graph = onnx.load_from_string(buffer.getvalue())
    entry = graph.metadata_props.add()
    entry.key, entry.value = ONNX_METADATA_KEY, json.dumps(meta)
    onnx.checker.check_model(graph)
    return graph.SerializeToString()


@contextlib.contextmanager
def exhaustive(module: torch.nn.Module):
    """Every ValuePropagation in `module` runs all its rounds while this lasts, then as before.

    Its eager loop stops once the values stop changing, a test on the data: a trace would fix
    the example's number of rounds into the graph. All the rounds give the same values."""
    saved = []
    for part in module.modules():
        if isinstance(part, ValuePropagation):
            saved.append((part, part.__dict__.get("exhaustive", _UNSET)))
            part.exhaustive = True
    try:
        yield
    finally:
        for part, value in saved:
            if value is _UNSET:
                del part.exhaustive  # back to the class's value
            else:
                part.exhaustive = value


_UNSET = object()
