"""README.md's commands run as written (issue 37), so the README cannot rot; so do those of the
notes in docs/ that README sends a user to (`NOTES`, issue 39).

Every fenced block of README.md and of each note in `NOTES` tagged `sh` (or untagged) is a list
of shell commands. A block is run, line by line in order and in one scratch directory (so a
later command reads what an earlier one wrote, as a user typing them would), unless the line
before its fence is the marker `<!-- readme-test: skip: REASON -->` (a long budget, a server,
the whole test suite); the marker is an HTML comment, so it does not show on the rendered page.
`python` is this test's interpreter (the README says to activate `.venv` or write
`.venv/bin/python`); `train.py`, `evaluate.py`, `sweep.py` and `checkpoints/pretrained/` are
the repository's. `tensorboard` lines start a server and are not run. Every command must exit 0
and print no traceback.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT

FENCE = re.compile(r"^```(\S*)\s*$")
SHELL = ("", "sh", "bash", "shell")
SKIP = re.compile(r"^<!-- readme-test: skip: .+ -->$")
SCRIPTS = ("train.py", "evaluate.py", "sweep.py")
SHIPPED = ("checkpoints/pretrained",)  # runs the repository ships, read by README's commands
SERVERS = ("tensorboard",)


def shell_blocks(text: str) -> list[tuple[int, list[str], bool]]:
    """(line number of the fence, the block's commands, skipped) for each shell block."""
    blocks, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        fence = FENCE.match(lines[i])
        if not fence:
            i += 1
            continue
        end = next(j for j in range(i + 1, len(lines)) if lines[j].startswith("```"))
        if fence[1] in SHELL:
            before = next((lines[j] for j in range(i - 1, -1, -1) if lines[j].strip()), "")
            commands = [x for x in lines[i + 1 : end] if x.strip() and not x.startswith("#")]
            blocks.append((i + 1, commands, bool(SKIP.match(before.strip()))))
        i = end + 1
    return blocks


def test_the_block_reader_sees_fences_tags_and_markers():
    text = "a\n```\nx 1\n\n# note\ny\n```\n<!-- readme-test: skip: long -->\n\n```sh\nz\n```\n"
    text += "```python\nimport q\n```\n"
    assert shell_blocks(text) == [(2, ["x 1", "y"], False), (10, ["z"], True)]


HOW_TO = ("USAGE", "MAZES", "LEARNERS", "SWING-GUIDE", "EXPORT", "DEVELOPMENT")
MEASURED = ("TABULAR-RESULTS", "MAZES-NEVER-SEEN", "SWING-LEARNING", "SWING-SPEED")
NOTES = ("README.md", *(f"docs/{name}.md" for name in HOW_TO + MEASURED))
BLOCKS = {
    note: shell_blocks((ROOT / note).read_text(encoding="utf-8")) for note in NOTES
}  # fmt: skip


def test_the_readme_has_runnable_blocks():
    assert any(not skipped for _, _, skipped in BLOCKS["README.md"])
    # (every skip names its reason: the marker's pattern demands one)


def test_the_notes_read_are_the_ones_readme_links():
    """Each docs/ note README.md links for how-to is read here, so its blocks are run too."""
    linked = set(re.findall(r"\]\((docs/[A-Z-]+\.md)", (ROOT / "README.md").read_text()))
    issue_notes = {"docs/NEWCOMER.md", "docs/CADENCE.md", "docs/PLANNER.md", "docs/RELIABILITY.md"}
    assert linked - issue_notes == set(NOTES) - {"README.md"}


@pytest.mark.parametrize(
    "where, commands",
    [
        (f"{note}:{line}", commands)
        for note, blocks in BLOCKS.items()
        for line, commands, skipped in blocks
        if not skipped
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_readme_commands_run_as_written(tmp_path, where, commands):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    python = bin_dir / "python"  # (a script, not a link: a venv's python finds it by its path)
    python.write_text(f'#!/bin/sh\nexec "{sys.executable}" "$@"\n')
    python.chmod(0o755)
    work = tmp_path / "clone"
    work.mkdir()
    for script in SCRIPTS:
        (work / script).symlink_to(ROOT / script)
    for shipped in SHIPPED:
        (work / shipped).parent.mkdir(parents=True, exist_ok=True)
        (work / shipped).symlink_to(ROOT / shipped)
    env = {
        **os.environ,
        "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
        "PYTHONPATH": str(ROOT),
    }
    for command in commands:
        if command.split()[0] in SERVERS:
            continue
        proc = subprocess.run(
            ["bash", "-c", command], cwd=work, env=env, capture_output=True, text=True
        )
        assert proc.returncode == 0, f"{where}: {command}\n{proc.stderr[-2000:]}"
        assert "Traceback" not in proc.stderr, f"{where}: {command}"
