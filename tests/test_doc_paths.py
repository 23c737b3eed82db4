"""Every path the docs name exists (issue 39): each backquoted token of every tracked .md file
(README, docs/, the notes beside the code, benchmarks/ and its reports) that looks like a path
of the repository, and every relative link target.

A token looks like a path when it has no spaces, flags, specs or patterns in it and contains a
`/` or ends in a known extension. One with a `/` must exist relative to the repository, to the
note's folder or to benchmarks/ (its reports name `results/...`), unless it starts with a prefix
of `NOT_IN_REPO`. A bare file name (`grid.py` in a list under `envs/`) must be the name of a
tracked file or folder, or one of the files a run writes (`RUN_FILES`).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

from tests.conftest import ROOT

EXTENSIONS = (
    ".py", ".md", ".yml", ".yaml", ".csv", ".npy", ".npz", ".json", ".txt", ".png", ".gif",
    ".toml", ".onnx", ".zip", ".pth", ".log",
)  # fmt: skip
# outputs, examples and places outside the repository, by prefix
NOT_IN_REPO = (
    "../",  # ../shared/anchors: reference data beside the checkout
    "shared/",  # the seeds and DESIGN.md beside the checkout
    "runs/", "results/runs/", "checkpoints/maze-", "checkpoints/swing-", "sweeps/",
    "export/", "RUN_DIR/", "EXPORT_DIR/",
    "eval/", "rollout/", "time/", "train/", "evolution/",  # TensorBoard tags, not files
)  # fmt: skip
# the files a run, a sweep, a benchmark or an export writes (not in the repository)
RUN_FILES = {
    "config.yml", "eval.json", "progress.csv", "qtable.npz", "best_qtable.npz", "model.zip",
    "best_model.zip", "genome.npz", "best_genome.npz", "policy.pth", "planner.json",
    "best_planner.json", "swingmaze_resume.npz", "policy.json", "policy.onnx", "qtable.csv",
    "sweep.yml", "summary.md", "best.yml", "history.png", "importance.png", "params.json",
    "result.json", "RESULTS-quick.md", "maze2d_regular_5x5.npy", "curves.png", "my-maze.csv",
    "policy.png", "episode.gif", "ref.gif",
}  # fmt: skip
FENCED = re.compile(r"^```.*?^```", re.S | re.M)
TOKEN = re.compile(r"`([^`\n]+)`")
LINK = re.compile(r"\]\(([^)\s]+)\)")
NOT_A_PATH = re.compile(r"[\s=<>*{}$:()\[\],|'\"]")


def tracked(pattern: str = "") -> list[str]:
    args = ["git", "ls-files", *([pattern] if pattern else [])]
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()


def path_tokens(markdown: str) -> list[str]:
    """The backquoted tokens outside fenced blocks that look like paths."""
    found = []
    for token in TOKEN.findall(FENCED.sub("", markdown)):
        if token.startswith(("-", ".")) or "://" in token or NOT_A_PATH.search(token):
            continue
        if "/" in token or token.endswith(EXTENSIONS):
            found.append(token)
    return found


def anchors(markdown: str) -> set[str]:
    """The anchors of a note's headings, as GitHub makes them (lower case, punctuation dropped,
    spaces to hyphens)."""
    headings = re.findall(r"^#+\s+(.+?)\s*$", FENCED.sub("", markdown), re.M)
    return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in headings}


def missing(where: Path, names: set[str]) -> list[str]:
    """The paths the note at `where` names that do not exist."""
    text = where.read_text(encoding="utf-8")
    bases = (ROOT, where.parent, ROOT / "benchmarks")
    out = []
    for token in path_tokens(text):
        if token.startswith(NOT_IN_REPO) or "__pycache__" in token:  # generated, not tracked
            continue
        if "/" in token:
            if not any((base / token).exists() for base in bases):
                out.append(token)
        elif token not in names and token not in RUN_FILES:
            out.append(token)
    for link in LINK.findall(FENCED.sub("", text)):
        if link.startswith(("http:", "https:", "mailto:")):
            continue
        target, _, anchor = link.partition("#")
        linked = where.parent / target if target else where
        if not linked.exists():
            out.append(f"link {link}")
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked.read_text()):
            out.append(f"link {link}")
    return out


def test_the_scan_sees_paths_and_leaves_the_rest():
    text = (
        "`envs/grid.py` and `grid.py`, `--hp x=1`, `maze:foo.csv`, `a b/c`, `eval/mean_reward`\n"
        "```sh\npython `not/this.py`\n```\n`q`, `.npy`, `swing/`, `config.yml`"
    )
    found = ["envs/grid.py", "grid.py", "eval/mean_reward", "swing/", "config.yml"]
    assert path_tokens(text) == found


def test_the_scan_finds_a_stale_path(tmp_path):
    names = {"grid.py"}
    note = tmp_path / "note.md"
    note.write_text(
        "# The top: it's here\n`agents/gone.py`, `gone.py`, `grid.py`, [x](gone.md), `runs/x.json`,"
        " [y](note.md#the-top-its-here), [w](#the-top-its-here), [v](#gone), `docs/CADENCE.md`,"
        " `results/holdout.json`, `config.yml`, [z](https://x.org/a)\n"
    )
    assert missing(note, names) == ["agents/gone.py", "gone.py", "link gone.md", "link #gone"]


def test_every_backquoted_path_in_the_docs_exists():
    files = tracked()
    names = {part for p in files for part in Path(p).parts}
    stale = {n: found for n in tracked("*.md") if (found := missing(ROOT / n, names))}
    assert stale == {}
