"""Search hyperparameters: `python sweep.py --algo q --env maze:random-10x10 --trials 20`.

Optuna's TPE sampler proposes settings; Ray Tune runs the trials on a local Ray (or a cluster:
`--address`), each trial the world's preset plus its settings over `--seeds` seeds, each seed a
normal run directory; a pruner stops trials whose evaluation curve falls behind. Writes
`sweeps/<name>/`: the trials, `best.yml` (a preset entry), `summary.md`, plots; its last stdout
line is `sweep: <directory>`. `--resume sweeps/<name>` continues an interrupted sweep.

The command's parser and logic: `agents/cli/sweep.py` (this file is its entry point only).
"""

import signal
import sys

if __name__ == "__main__":  # Ctrl-C while the libraries load: exit 130, no traceback
    signal.signal(signal.SIGINT, lambda signum, frame: sys.exit(130))

from agents.cli.common import run_script
from agents.cli.sweep import main

if __name__ == "__main__":
    run_script(main)
