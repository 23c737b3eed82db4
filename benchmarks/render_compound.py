"""Draw the compound maze: `python benchmarks/render_compound.py [--layout L] [--policy]`.

Writes the layout as the `rgb_array` render mode draws it to docs/compound.png (or `--out`) and
prints the `ansi` drawing. `--policy` adds the arrows of a cost-optimal policy (run-to-wall
moves get a bigger arrow head in the PNG and a doubled arrow, `>>`, in the text).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # run as a script from anywhere: the repo's modules come first

import envs  # noqa: E402
from agents.cli import run_main  # noqa: E402
from envs.compound import DEFAULT_LAYOUT  # noqa: E402
from envs.evaluation import optimal_costs, toward_goal  # noqa: E402
from envs.render import grid_ansi, grid_rgb  # noqa: E402
from evaluate import policy_arrows, save_png  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--layout", default=DEFAULT_LAYOUT, help="a bundled layout name or a path")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "compound.png")
    p.add_argument("--policy", action="store_true", help="draw a cost-optimal policy")
    args = p.parse_args(argv)
    env = envs.make(f"compound:{args.layout}")
    world = env.unwrapped
    arrows = None
    if args.policy:
        arrows = policy_arrows(env, toward_goal(world.model, optimal_costs(world.model)))
    save_png(args.out, grid_rgb(world.grid, arrows=arrows))
    print(grid_ansi(world.grid, arrows=arrows), end="")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
