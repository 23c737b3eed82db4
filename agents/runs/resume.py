"""What `train.py --resume RUN_DIR` does to a run directory's logs before training goes on.

The checkpoint is the run's last evaluation, at step t. Rows the stopped run logged after it
are dropped from `progress.csv`, and TensorBoard is told to hide events after step t
(`purge_step`), so the curves carry on from t without repeated steps.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from agents.monitor import signal_safe_logger
from safeio import atomic
from safeio.errors import InputError
from safeio.reading import check_regular, file_kind

PROGRESS_FILE = "progress.csv"
STEP_COLUMN = "time/total_timesteps"
MAX_PROGRESS_BYTES = 256 * 2**20


def trim_progress(run_dir: Path, step: int, rows: int | None = None) -> tuple[list[str], int]:
    """Keep the rows of `progress.csv` up to `step`, and no more than the first `rows` of them
    when the checkpoint counted the rows written before it (a DQN or PPO checkpoint written
    between steps: rows of its step logged after it are dropped too); rewritten atomically.
    Returns the header and the number of rows kept."""
    path = Path(run_dir) / PROGRESS_FILE
    if file_kind(path) == "missing":
        return [], 0
    check_regular(path, MAX_PROGRESS_BYTES)
    try:
        lines = list(csv.reader(io.StringIO(path.read_text())))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{path}: corrupt ({exc.__class__.__name__})") from None
    if not lines:
        return [], 0
    header = lines[0]
    if STEP_COLUMN not in header:
        raise InputError(f"{path}: no {STEP_COLUMN} column")
    column = header.index(STEP_COLUMN)
    kept = []
    for row in lines[1:]:
        try:
            if len(row) == len(header) and int(float(row[column])) <= step:
                kept.append(row)
        except (ValueError, OverflowError):
            raise InputError(f"{path}: a row whose {STEP_COLUMN} is not a number") from None
    if rows is not None:
        kept = kept[:rows]
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([header, *kept])
    atomic.write_text(path, out.getvalue())
    return header, len(kept)


def resumed_logger(run_dir: Path, step: int, rows: int | None = None):
    """SB3's logger (CSV + TensorBoard, as `TrainingMonitor` configures) continuing a run whose
    last checkpoint is at `step` (and counted `rows` rows: `trim_progress`); `rows_kept` says
    how many rows the log goes on from."""
    from stable_baselines3.common.logger import CSVOutputFormat, TensorBoardOutputFormat
    from torch.utils.tensorboard import SummaryWriter

    header, kept = trim_progress(run_dir, step, rows)
    progress = Path(run_dir) / PROGRESS_FILE

    class AppendingCSV(CSVOutputFormat):
        """SB3's CSV writer on the kept file: its columns, new rows after its last."""

        def __init__(self, filename: str):
            self.file = open(filename, "r+" if header else "w+")  # noqa: SIM115 - Logger closes
            self.file.seek(0, io.SEEK_END)
            self.keys = list(header)
            self.separator, self.quotechar = ",", '"'

    class PurgingTensorBoard(TensorBoardOutputFormat):
        """SB3's TensorBoard writer; events after `step` from the stopped run are hidden."""

        def __init__(self, folder: str):
            self.writer = SummaryWriter(log_dir=folder, purge_step=step + 1)
            self._is_closed = False

    logger = signal_safe_logger(
        run_dir, [AppendingCSV(str(progress)), PurgingTensorBoard(str(run_dir))]
    )
    logger.rows_kept = kept
    return logger
