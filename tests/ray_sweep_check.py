"""A sweep through faults, run by tests/test_sweep.py inside a private network namespace (only
loopback up: Ray binds to 127.0.0.1 there). Prints one JSON object of what it saw.

    python tests/ray_sweep_check.py WORKDIR

1. `sweep.py` starts 4 trials of 3 seeds, one at a time; once a trial has evaluated with its
   last seed still ahead, its Ray worker is killed with SIGKILL (the trial must be retried,
   and the report must say so).
2. Once two trials have completed, the sweep gets SIGINT (Ctrl-C): it must stop, exit 130 and
   name the `--resume` command. (A fourth trial keeps the sweep running then: the retried one
   may run beside the third and end with it.)
3. `sweep.py --resume` must complete the sweep.
Throughout, every listening socket must be on loopback.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ["--algo", "q", "--env", "maze:regular-5x5", "--trials", "4", "--seeds", "3",
         "--episodes", "100", "--concurrent", "1", "--pruner", "none", "--cpus", "2",
         "--hp", "eval_every=500", "--name", "faults"]  # fmt: skip
# (eval_every 500, finer than the world's 1,000 (hyperparams/cadence.yml): a trial then takes
# long enough to be caught running by the kill and by the Ctrl-C)


def listening() -> list[str]:
    """Local addresses of every listening TCP/UDP socket (ss), loopback or not."""
    out = subprocess.run(["ss", "-Hltun"], capture_output=True, text=True).stdout
    return [line.split()[4] for line in out.splitlines() if len(line.split()) > 4]


def on_loopback(address: str) -> bool:
    host = address.rsplit(":", 1)[0].strip("[]")
    return host.removeprefix("::ffff:").startswith("127.") or host == "::1"


def mid_trial(trial: Path) -> bool:
    """The trial has written events and its last seed (of 3) has not begun: killed now, it
    has a whole seed's run ahead (a kill near its end could miss its worker)."""
    seeds = list(trial.glob("seed-*"))
    return 0 < len(seeds) < 3 and any(trial.glob("seed-*/events.out.tfevents.*"))


def running_trial_worker(trials: Path, complete) -> list[int]:
    """The process id of the Ray worker running an unfinished trial: its TensorBoard writer
    names its process in the event file's name (events.out.tfevents.<time>.<host>.<pid>.0)."""
    for trial in trials.glob("trial-*"):
        if mid_trial(trial) and not complete(trial):
            for events in trial.glob("seed-*/events.out.tfevents.*"):
                return [int(events.name.split(".")[-2])]
    return []


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.time() + timeout
    while not condition():
        if time.time() > deadline:
            raise SystemExit(f"timed out waiting for {what}")
        time.sleep(0.05)


def main(workdir: Path) -> int:
    seen: dict = {"sockets": set()}
    trials = workdir / "sweeps" / "faults" / "trials"

    def complete(trial: Path) -> bool:
        result = trial / "result.json"
        lines = result.read_text().splitlines() if result.exists() else []
        return bool(lines) and json.loads(lines[-1]).get("complete", False)

    def evaluating() -> bool:  # a trial has evaluated, its last seed is to come
        seen["sockets"].update(listening())
        return any(mid_trial(t) and not complete(t) for t in trials.glob("trial-*"))

    def completed(n: int):
        def check() -> bool:
            seen["sockets"].update(listening())
            return sum(complete(t) for t in trials.glob("trial-*")) >= n

        return check

    cmd = [sys.executable, str(ROOT / "sweep.py")]
    log = (workdir / "sweep.log").open("w")  # a file: a full pipe would block the sweep
    proc = subprocess.Popen([*cmd, *SWEEP], cwd=workdir, stdout=log, stderr=subprocess.STDOUT)
    wait_for(evaluating, 900, "a trial's first evaluation")  # ceilings: Ray on 2 busy cores
    killed = running_trial_worker(trials, complete)
    for pid in killed:
        os.kill(pid, signal.SIGKILL)
    wait_for(completed(2), 900, "two completed trials")  # the killed one rerun among them
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=600)
    log.close()
    out = (workdir / "sweep.log").read_text()
    resumed = subprocess.run([*cmd, "--resume", "sweeps/faults", "--cpus", "2"], cwd=workdir,
                             capture_output=True, text=True, timeout=1080)  # fmt: skip
    print(json.dumps({
        "killed": killed,
        "first_exit": proc.returncode,
        "first_out": out[-3000:],
        "resume_exit": resumed.returncode,
        "resume_out": (resumed.stdout + resumed.stderr)[-3000:],
        "sockets": sorted(seen["sockets"]),
        "off_loopback": sorted(a for a in seen["sockets"] if not on_loopback(a)),
    }))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
