"""Score runs against their world's optimum, print a world's optimum, compare runs.

python evaluate.py RUN_DIR [--json] [--render FILE.png] [--gif FILE.gif] [--env maze:FILE]
python evaluate.py --optimum --env ENV [--json] [--render FILE.png] [--gif FILE.gif]
python evaluate.py --compare RUN_DIR... [--plot FILE.png [--log-steps]]
python evaluate.py RUN_DIR --export DIR [--format json|onnx]

The command's parser and logic: `agents/cli/evaluate.py` (this file is its entry point only).
"""

import signal
import sys

if __name__ == "__main__":  # Ctrl-C while the libraries load: exit 130, no traceback
    signal.signal(signal.SIGINT, lambda signum, frame: sys.exit(130))

from agents.cli.common import run_script
from agents.cli.evaluate import main

if __name__ == "__main__":
    run_script(main)
