"""Train a learner on a world: `python train.py --algo q --env maze:random-10x10`.

Writes a run directory (config.yml, the model, progress.csv, TensorBoard events, eval.json),
prints the evaluation, and as its last stdout line `run: <run directory>`.

The command's parser and logic: `agents/cli/train.py` (this file is its entry point only).
"""

import signal
import sys

if __name__ == "__main__":  # Ctrl-C while the libraries load: exit 130, no traceback
    signal.signal(signal.SIGINT, lambda signum, frame: sys.exit(130))

from agents.cli.common import run_script
from agents.cli.train import main

if __name__ == "__main__":
    run_script(main)
