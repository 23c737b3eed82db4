"""Robot in the loop: the simulator and the exported controller as two OS processes, talking
over a pipe in real time, the way a robot calls its controller (issue 35).

    .venv/bin/python -m benchmarks.robot_loop EXPORT_DIR [--delay-ms 200] [--seconds 60]
        [--seed 0] [--deadline-ms 25] [--hp KEY=VALUE ...] [--json]

The simulator (this process) runs Swing-v0 in the world the policy was exported from
(`benchmarks.robot_common.exported_world`, `--hp` adds or overrides Swing-v0 options: model
error, noise; not `robot`, `action_delay_s` or the jitter, since the simulator applies the delay
itself, whole decisions, no jitter) and paces itself to the wall clock: at each decision
boundary k (every `decision_dt`, 50 ms) it sends the observation, one JSON line, to the
controller process (`python -m benchmarks.robot_loop --serve EXPORT_DIR`, which imports
`swingmaze_controller` and numpy only: it calls `reset()` once, then `act(observation)` per
message and answers with the action). The command decided on observation k takes effect at
boundary k + n, n = delay / decision_dt (the robot's delay, a whole number of decisions), if it
has arrived by `--deadline-ms` after that boundary's wall-clock time; with no delay the
simulator waits for it there, up to the deadline, so a prompt reply is applied at once. A
command that misses its deadline is *late*: the robot keeps its last command and applies the
late one at the first boundary it has arrived by (unless a newer one is due there). Late
commands are counted and reported, as is each reply's round trip. So a run where no command is
late is deterministic: it is the offline run of the same policy with every command applied n
decisions late, and the report puts it beside that run (`controller_rollout` with Swing-v0's own
`action_delay_s`; delay 0: none), amplitudes and whether the two episodes' half swings agree bit
for bit.

Bad input (no export, a policy for a maze, a delay that is not a whole number of decisions, a
bad option) gives one `error:` line and exit 2; a controller process that dies or refuses an
observation likewise, naming it.
"""

from __future__ import annotations

import argparse
import json
import math
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

DEADLINE_MS = 25.0  # half a decision: a reply after that is late for its boundary


# -- the controller process ---------------------------------------------------------------------
def serve(export_dir: str, rfile, wfile) -> int:
    """The controller side: load the policy, answer `{"reset": true}` with `{"ready": true}`
    (after `policy.reset()` where it has one) and `{"k": K, "obs": [...]}` with
    `{"k": K, "action": A}`, until `{"bye": true}` or end of input."""
    import numpy as np

    import swingmaze_controller as controller

    def say(message: dict) -> None:
        wfile.write(json.dumps(message) + "\n")
        wfile.flush()

    try:
        policy = controller.load(export_dir)
    except controller.ControllerError as exc:
        say({"error": str(exc)})
        return 2
    for line in rfile:
        message = json.loads(line)
        if message.get("bye"):
            break
        if message.get("reset"):
            if hasattr(policy, "reset"):
                policy.reset()
            say({"ready": True})
            continue
        try:
            action = policy.act(np.asarray(message["obs"], dtype=np.float32))
        except controller.ControllerError as exc:
            say({"k": message.get("k"), "error": str(exc)})
            return 2
        say({"k": message["k"], "action": int(action)})
    return 0


# -- the simulator process ----------------------------------------------------------------------
class LoopError(Exception):
    """The loop cannot go on: the controller process died or refused an observation."""


class ControllerProcess:
    """The controller as a child process on pipes; a thread stamps each reply as it arrives."""

    def __init__(self, export_dir: str):
        from benchmarks.common import ROOT

        where = str(Path(export_dir).resolve())
        self.process = subprocess.Popen(
            [sys.executable, "-m", "benchmarks.robot_loop", "--serve", where],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1, cwd=ROOT,
        )  # fmt: skip
        self.replies: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.replies.put((time.perf_counter(), json.loads(line)))
        self.replies.put((time.perf_counter(), None))  # its end

    def send(self, message: dict) -> None:
        assert self.process.stdin is not None
        try:
            self.process.stdin.write(json.dumps(message) + "\n")
            self.process.stdin.flush()
        except (BrokenPipeError, OSError):
            raise LoopError("the controller process has stopped") from None

    def reply(self, until: float | None) -> tuple[float, dict] | None:
        """The next reply, waiting until perf_counter time `until` (None: for ever)."""
        timeout = None if until is None else max(0.0, until - time.perf_counter())
        try:
            arrived, message = self.replies.get(timeout=timeout)
        except queue.Empty:
            return None
        if message is None:
            raise LoopError(f"the controller process ended (exit {self.process.wait()})")
        if "error" in message:
            raise LoopError(f"controller: {message['error']}")
        return arrived, message

    def close(self) -> None:
        try:
            self.send({"bye": True})
        except LoopError:
            pass
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def first_observation(export_dir: str):
    """The first observation of the world `export_dir`'s policy runs in (the Box one)."""
    import envs
    from benchmarks.robot_common import exported_world

    mode, options = exported_world(export_dir)
    return envs.make(f"swing:{mode}", observation="box", **options).reset(seed=0)[0]


def delay_decisions(delay_s: float, decision_dt: float) -> int:
    n = round(delay_s / decision_dt)
    if delay_s < 0 or abs(n * decision_dt - delay_s) > 1e-9:
        raise ValueError(
            f"--delay-ms {delay_s * 1000:g}: must be a whole number of decisions "
            f"({decision_dt * 1000:g} ms each), >= 0"
        )
    return n


def run_loop(
    export_dir: str,
    delay_s: float = 0.0,
    seconds: float = 60.0,
    seed: int = 0,
    deadline_s: float = DEADLINE_MS / 1000,
    world: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One real-time episode of `seconds` of the exported policy in `export_dir` in its own
    process, the simulator here; its amplitude, late commands and round trips."""
    import numpy as np

    import envs
    from benchmarks.robot_common import exported_world
    from envs.swing.control import settled_amplitude_deg

    mode, options = exported_world(export_dir)
    options = {**options, **(world or {}), "episode_seconds": seconds}
    timing = sorted(
        set(world or {}) & {"robot", "action_delay_s", "delay_jitter_s", "delay_jitter"}
    )
    if timing:
        raise ValueError(
            f"--hp env.{timing[0]}: the simulator applies the robot's delay itself (--delay-ms; "
            "no jitter); give model error and noise option by option"
        )
    env = envs.make(f"swing:{mode}", observation="box", **options).unwrapped
    dt = env.decision_dt
    n = delay_decisions(delay_s, dt)
    obs, _ = env.reset(seed=seed)
    controller = ControllerProcess(export_dir)
    decided: dict[int, int] = {}  # decision k -> the command decided on observation k
    sent: dict[int, float] = {}
    round_trips: list[float] = []
    late: list[int] = []
    applied, steps, over = 0, 0, False  # before any command arrives the robot holds action 0
    try:
        controller.send({"reset": True})
        controller.reply(None)
        start = time.perf_counter()
        for k in range(env.max_steps):
            boundary = start + k * dt
            time.sleep(max(0.0, boundary - time.perf_counter()))
            sent[k] = time.perf_counter()
            controller.send({"k": k, "obs": np.asarray(obs, dtype=np.float64).tolist()})
            due = k - n
            until = boundary + deadline_s
            while due >= 0 and due not in decided:  # wait for the one due now, to its deadline
                got = controller.reply(until)
                if got is None:
                    late.append(due)
                    break
                arrived, message = got
                decided[message["k"]] = message["action"]
                round_trips.append(arrived - sent[message["k"]])
            while True:  # and take what else has come in by now, without waiting
                got = controller.reply(time.perf_counter())
                if got is None:
                    break
                arrived, message = got
                decided[message["k"]] = message["action"]
                round_trips.append(arrived - sent[message["k"]])
            ready = [j for j in decided if j <= due]
            if ready:
                applied = decided[max(ready)]
            obs, _, terminated, truncated, info = env.step(applied)
            steps += 1
            if terminated or truncated:
                over = bool(info["over_the_top"])
                break
        wall = time.perf_counter() - start
    finally:
        controller.close()
    swings = env.world.half_swings()
    if over:
        amplitude = math.degrees(env.max_angle) if env.max_angle is not None else 180.0
    else:
        amplitude = settled_amplitude_deg(swings, env.world.time)
    trips_ms = np.array(round_trips) * 1000
    return {
        "amplitude_deg": amplitude,
        "half_swings": swings,
        "steps": steps,
        "simulated_s": env.world.time,
        "wall_s": wall,
        "late_commands": len(late),
        "late_decisions": late[:20],
        "round_trip_p50_ms": float(np.percentile(trips_ms, 50)) if len(trips_ms) else None,
        "round_trip_p99_ms": float(np.percentile(trips_ms, 99)) if len(trips_ms) else None,
        "round_trip_max_ms": float(trips_ms.max()) if len(trips_ms) else None,
    }


def offline_run(
    export_dir: str, delay_s: float, seconds: float, seed: int, world: dict | None = None
) -> dict[str, Any]:
    """The same policy in this process with every command applied `delay_s` late by Swing-v0
    itself (`action_delay_s`; delay 0: the option not given)."""
    import swingmaze_controller as controller
    from benchmarks.robot_common import controller_rollout, exported_world

    mode, options = exported_world(export_dir)
    options = {**options, **(world or {}), "episode_seconds": seconds}
    if delay_s:
        options["action_delay_s"] = delay_s
    try:
        return controller_rollout(controller.load(export_dir), mode, seed=seed, **options)
    except TypeError as exc:  # a Swing-v0 without the robot model (issue 35, part A)
        raise ValueError(f"the offline run: Swing-v0 has no such option ({exc})") from None


def compare(export_dir: str, delay_s: float, seconds: float, seed: int = 0,
            deadline_s: float = DEADLINE_MS / 1000, world: dict | None = None) -> dict:  # fmt: skip
    """The two-process run beside the offline one: both amplitudes, their ratio, and whether
    the half swings agree bit for bit."""
    loop = run_loop(export_dir, delay_s, seconds, seed, deadline_s, world)
    offline = offline_run(export_dir, delay_s, seconds, seed, world)
    if offline["amplitude_deg"]:
        ratio = loop["amplitude_deg"] / offline["amplitude_deg"]
    else:  # a policy that does not swing at all: 1 if the loop does not either
        ratio = None if loop["amplitude_deg"] else 1.0
    return {
        "export": str(export_dir),
        "delay_ms": delay_s * 1000,
        "seconds": seconds,
        "seed": seed,
        "world": world or {},
        "loop": {k: v for k, v in loop.items() if k != "half_swings"},
        "offline_amplitude_deg": offline["amplitude_deg"],
        "amplitude_ratio": ratio,
        "identical": loop["half_swings"] == offline["half_swings"],
    }


def parse_options(pairs: list[str]) -> dict[str, Any]:
    """`--hp KEY=VALUE` pairs (values as YAML, as train.py's --hp reads them)."""
    import yaml

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ValueError(f"--hp {pair!r}: expected KEY=VALUE")
        out[key.removeprefix("env.")] = yaml.safe_load(value)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("export", help="an export directory (evaluate.py RUN --export DIR)")
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument(
        "--delay-ms",
        type=float,
        default=0.0,
        help="the robot's delay: a whole number of decisions (50 ms each)",
    )
    parser.add_argument("--seconds", type=float, default=60.0, help="episode length (wall s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--deadline-ms",
        type=float,
        default=DEADLINE_MS,
        help="how long after its boundary a command may arrive (default 25)",
    )
    parser.add_argument(
        "--hp",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="Swing-v0 options (model error, noise: env.mass_scale=0.9 ...)",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    if args.serve:
        return serve(args.export, sys.stdin, sys.stdout)

    from safeio.errors import InputError

    try:
        if not (Path(args.export) / "policy.json").is_file():
            raise ValueError(f"{args.export}: no policy.json (evaluate.py RUN --export DIR)")
        if not (0 < args.seconds <= 3600) or not (0 <= args.deadline_ms < 50):
            raise ValueError("--seconds must be in (0, 3600], --deadline-ms in [0, 50)")
        world = parse_options(args.hp)
        result = compare(args.export, args.delay_ms / 1000, args.seconds, args.seed,
                         args.deadline_ms / 1000, world)  # fmt: skip
    except (InputError, ValueError, LoopError, KeyError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
        return 0
    loop = result["loop"]
    ratio = result["amplitude_ratio"]
    print(f"two processes, real time: {loop['amplitude_deg']:.3f} deg over {loop['steps']} "
          f"decisions ({loop['wall_s']:.1f} s wall), {loop['late_commands']} late commands, "
          f"round trip p50 {loop['round_trip_p50_ms']:.3f} ms, p99 "
          f"{loop['round_trip_p99_ms']:.3f} ms")  # fmt: skip
    print(f"offline, delay {result['delay_ms']:g} ms: {result['offline_amplitude_deg']:.3f} deg")
    print(
        f"ratio {ratio:.4f}" if ratio is not None else "ratio: offline amplitude is 0",
        "(half swings identical)" if result["identical"] else "(half swings differ)",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
