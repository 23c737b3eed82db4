"""`Mazes-v0` (spec `mazes:<family>-<rows>x<cols>`): a new maze at every reset, scored on a fixed
test set of mazes that training never draws.

A maze is a pure function of (family, rows, cols, seed, placement): the seed draws the layout
(`envs/generators.py`) and, with `placement=random`, the start and the goal. Training draws its
seeds from `train_seeds`, the evaluator (`TestSetEvaluator`, envs/family_evaluation.py) plays
every maze of `test_seeds`, and the two sets are disjoint twice over: as seed ranges (checked
when the world is built) and as mazes (a training draw whose layout is a test maze's is drawn
again), so no test maze is ever trained on, even where two seeds give the same layout.
How and why: envs/GENERALIZATION.md.
"""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.generators import perfect_maze, random_maze
from envs.grid import STEP_NAMES, block_grid
from envs.grid_world import GridWorld, grid_model
from envs.maze import GOAL_REWARD, STEP_PENALTY
from envs.options import check_world_options
from safeio.errors import InputError, did_you_mean

FAMILIES = ("perfect", "prim", "random")  # DFS perfect mazes, Prim perfect mazes, random walls
PLACEMENTS = ("random", "corners")
SPEC = re.compile(r"^(?P<family>[a-z]+)-(?P<rows>[0-9]{1,4})x(?P<cols>[0-9]{1,4})$")
MAX_SIDE = 255  # 65k cells: each reset builds a maze; beyond this use `maze:` files
TRAIN_START = 1_000_000  # a pool of N training mazes is seeds TRAIN_START .. TRAIN_START + N - 1
SEED_LIMIT = 2**32
DEFAULT_TEST_SEEDS = (0, 100)
DEFAULT_TRAIN_SEEDS = (TRAIN_START, SEED_LIMIT)
MAX_TEST_MAZES = 10_000
CACHE_MAZES = 10_000  # training pools up to this size keep their mazes built
REDRAWS = 1_000  # draws that may hit a test maze before the split is refused as too small
WALL, GOAL, AGENT = 0, 1, 2  # the image's channels


def parse_family(name: str) -> tuple[str, int, int]:
    """`perfect-11x11` -> ("perfect", 11, 11), checked."""
    match = SPEC.match(name)
    if match is None or match["family"] not in FAMILIES:
        family = name.partition("-")[0]
        raise InputError(
            f"--env mazes:{name}: expected <family>-<rows>x<cols> with family one of "
            f"{', '.join(FAMILIES)}, e.g. mazes:perfect-11x11{did_you_mean(family, FAMILIES)}"
        )
    family, rows, cols = match["family"], int(match["rows"]), int(match["cols"])
    low = 3 if family != "random" else 2
    if not (low <= rows <= MAX_SIDE and low <= cols <= MAX_SIDE):
        raise InputError(f"--env mazes:{name}: rows and cols must be in [{low}, {MAX_SIDE}]")
    if family != "random" and (rows % 2 == 0 or cols % 2 == 0):
        raise InputError(f"--env mazes:{name}: a {family} maze needs odd rows and cols")
    return family, rows, cols


def seed_range(value, name: str, default: tuple[int, int], pool_start: int) -> tuple[int, int]:
    """`[lo, hi]` (seeds lo .. hi - 1) or `N` (the N seeds from `pool_start`); None: default."""
    if value is None:
        return default
    if isinstance(value, int) and not isinstance(value, bool):
        value = [pool_start, pool_start + value]
    ok = (
        isinstance(value, list | tuple)
        and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
        and 0 <= value[0] < value[1] <= SEED_LIMIT
    )
    if not ok:
        raise InputError(
            f"--hp env.{name}={value!r}: must be a number of mazes N >= 1 or a seed range "
            f"[lo, hi] with 0 <= lo < hi <= {SEED_LIMIT}"
        )
    return int(value[0]), int(value[1])


class DrawnMaze(GridWorld):
    """One maze of a family, as a finite world (model, BFS distances, one start, one goal)."""

    family = "maze"
    action_names = STEP_NAMES

    def __init__(self, free: np.ndarray, start, goal, source: str, rewards, max_episode_steps):
        grid = block_grid(free, [start], [goal], source)
        step_reward, goal_reward = rewards
        model = grid_model(grid, step_reward, goal_reward)
        self._setup(grid, model, False, max_episode_steps, None)
        self.step_reward = step_reward
        self.static = np.zeros((3, *free.shape), dtype=np.float32)  # walls and goal
        self.static[WALL] = ~free
        self.static[GOAL][goal] = 1.0


def make_maze(family: str, rows: int, cols: int, seed: int, placement: str) -> tuple:
    """(free mask, start cell, goal cell) of the family's maze for `seed`."""
    if family == "random":
        free = random_maze(rows, cols, seed=seed)
    else:
        free = perfect_maze(rows, cols, seed=seed, method="dfs" if family == "perfect" else "prim")
    if placement == "corners":
        return free, (0, 0), (rows - 1, cols - 1)
    # Start and goal: two distinct cells of the top-left cell's region (random walls may cut
    # others off; a perfect maze is one region), drawn from a generator of their own.
    region = np.argwhere(free if family != "random" else _region(free, (0, 0)))
    rng = np.random.default_rng([seed, 1])
    start, goal = (tuple(int(x) for x in region[k]) for k in rng.choice(len(region), 2, False))
    return free, start, goal


def _region(free: np.ndarray, cell) -> np.ndarray:
    """The free cells reachable from `cell` (4-neighbour flood fill)."""
    seen = np.zeros_like(free)
    seen[cell] = True
    frontier = seen.copy()
    while frontier.any():
        grown = np.zeros_like(free)
        grown[1:] |= frontier[:-1]
        grown[:-1] |= frontier[1:]
        grown[:, 1:] |= frontier[:, :-1]
        grown[:, :-1] |= frontier[:, 1:]
        frontier = grown & free & ~seen
        seen |= frontier
    return seen


class MazesEnv(gym.Env):
    """
    ## Description
    A maze drawn anew at every reset from a family of generated mazes (`perfect`: DFS perfect
    mazes, DeepMaze's kind; `prim`: Prim perfect mazes; `random`: random walls), to learn to
    solve mazes rather than one maze. Evaluation plays a fixed test set that training never
    draws (`test_seeds`, default the 100 mazes of seeds 0-99).

    ## Action Space
    `Discrete(4)`: 0 NORTH, 1 EAST, 2 SOUTH, 3 WEST. A move into a wall or off the grid stays put.

    ## Observation Space
    `Box(0, 1, (3, rows, cols))` (the frame's size with `max_train_size`): the whole maze as an
    image, channels walls, goal, agent; with `view=k` (odd) a k x k window centred on the agent
    (the POMDP variant; outside the grid reads as wall).

    ## Rewards
    As `Maze-v0`: +1 for the step onto the goal, `-0.1 / (rows * cols)` for any other step;
    `step_reward`, `goal_reward` change them.

    ## Starting State
    A maze from `train_seeds` (a range `[lo, hi]`, or `N`: a fixed pool of N mazes), at its
    start: two distinct cells drawn with the maze (`placement=random`, DeepMaze's) or the
    top-left and bottom-right corners (`placement=corners`). `min_train_size=m` (a curriculum)
    makes each training maze m to rows cells a side, drawn with it, walled into the full frame;
    the test mazes keep the full size. `max_train_size=M` (>= rows, cols) makes the frame M x M
    and the training mazes up to M a side (from m, or from rows without it); each test maze,
    rows x cols, sits walled in the frame's top-left corner. `reset(options={"maze_seed": n})`
    plays the maze of seed n.

    ## Episode End
    Terminated on reaching the goal; truncated after `max_episode_steps` (default 4 x the
    drawn maze's free cells).

    ## Arguments
    `mazes` (`<family>-<rows>x<cols>`), `train_seeds`, `test_seeds`, `placement`,
    `min_train_size`, `final_min_train_size`, `curriculum_episodes`, `max_train_size`, `view`,
    `step_reward`, `goal_reward`, `max_episode_steps`.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}
    family = "mazes"
    action_names = STEP_NAMES
    image_observation = True  # agents/deep/sb3.py puts a CNN on it

    def __init__(
        self,
        mazes: str = "perfect-11x11",
        train_seeds: int | list[int] | None = None,
        test_seeds: int | list[int] | None = None,
        placement: str = "random",
        min_train_size: int | None = None,
        final_min_train_size: int | None = None,
        curriculum_episodes: int = 0,
        max_train_size: int | None = None,
        view: int | None = None,
        step_reward: float | None = None,
        goal_reward: float = GOAL_REWARD,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
    ):
        options = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        check_world_options("Mazes-v0", options)  # envs/options.py
        self.mazes = mazes
        self.maze_family, self.rows, self.cols = parse_family(mazes)
        self.test_seeds = seed_range(test_seeds, "test_seeds", DEFAULT_TEST_SEEDS, 0)
        self.train_seeds = seed_range(train_seeds, "train_seeds", DEFAULT_TRAIN_SEEDS, TRAIN_START)
        (lo, hi), (t_lo, t_hi) = self.train_seeds, self.test_seeds
        if lo < t_hi and t_lo < hi:
            raise InputError(
                f"--hp env.train_seeds={list(self.train_seeds)} overlaps "
                f"test_seeds={list(self.test_seeds)}: the training and test mazes must differ"
            )
        if t_hi - t_lo > MAX_TEST_MAZES:
            raise InputError(f"--hp env.test_seeds: at most {MAX_TEST_MAZES} test mazes")
        if view is not None and view % 2 == 0:
            raise InputError(f"--hp env.view={view}: must be odd (the agent at its centre)")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(f"render_mode '{render_mode}': expected one of ansi, rgb_array")
        if max_train_size is not None and max_train_size < max(self.rows, self.cols):
            raise InputError(
                f"--hp env.max_train_size={max_train_size}: smaller than the mazes "
                f"({self.rows}x{self.cols})"
            )
        self.max_train_size = max_train_size
        # The image's frame: the test mazes' size, or the largest training maze's.
        self.frame = (max(self.rows, max_train_size or 0), max(self.cols, max_train_size or 0))
        largest = max(self.frame)
        if min_train_size is not None and min_train_size > largest:
            raise InputError(
                f"--hp env.min_train_size={min_train_size}: larger than the mazes "
                f"({self.rows}x{self.cols})"
                + (f" and max_train_size={max_train_size}" if max_train_size else "")
            )
        if final_min_train_size is not None and not (
            min_train_size is not None and min_train_size <= final_min_train_size <= largest
        ):
            raise InputError(
                f"--hp env.final_min_train_size={final_min_train_size}: needs min_train_size "
                f"<= it <= the largest training side ({largest})"
            )
        if curriculum_episodes and final_min_train_size is None:
            raise InputError(
                f"--hp env.curriculum_episodes={curriculum_episodes}: needs final_min_train_size"
            )
        self.min_train_size = min_train_size
        self.final_min_train_size = final_min_train_size
        self.curriculum_episodes = curriculum_episodes
        if (
            final_min_train_size is not None
            and hi - lo <= CACHE_MAZES
            and not any(self._side(seed) >= final_min_train_size for seed in range(lo, hi))
        ):
            raise InputError(
                f"--hp env.final_min_train_size={final_min_train_size}: no training maze of "
                f"train_seeds={list(self.train_seeds)} is that large"
            )
        self.draws = 0  # training draws of this copy: where the curriculum stands
        self.placement, self.view, self.render_mode = placement, view, render_mode
        if step_reward is None:
            step_reward = -STEP_PENALTY / (self.rows * self.cols)
        self.rewards = (float(step_reward), float(goal_reward))
        self.cap = max_episode_steps
        self._cache: dict[int, DrawnMaze] = {}
        self._test: list[DrawnMaze] | None = None
        # The test layouts, generated once: for the training draws' check, and kept until
        # `maze` builds each test maze from its own.
        self._test_layouts = {seed: self._layout(seed) for seed in range(t_lo, t_hi)}
        self.test_layouts = {free.tobytes() for free, _, _ in self._test_layouts.values()}
        shape = (3, view, view) if view else (3, *self.frame)
        self.observation_space = spaces.Box(0.0, 1.0, shape=shape, dtype=np.float32)
        self.action_space = spaces.Discrete(4)
        self.maze_seed, self.world = self.draw(np.random.default_rng(0))
        self.s, self.elapsed = int(self.world.model.starts[0]), 0

    # --- the mazes ---------------------------------------------------------------------------
    def _layout(self, seed: int) -> tuple:
        """(free mask, start, goal) of `seed`'s maze. A training seed under `min_train_size` or
        `max_train_size` draws its size too (from its own generator), and a maze smaller than
        the frame sits in its top-left corner, walled around: one image shape for one network."""
        rows, cols = self.rows, self.cols
        side = self._side(seed)
        if side is not None:
            rows, cols = min(side, self.frame[0]), min(side, self.frame[1])
        free, start, goal = make_maze(self.maze_family, rows, cols, seed, self.placement)
        if free.shape != self.frame:
            frame = np.zeros(self.frame, dtype=bool)
            frame[:rows, :cols] = free
            free = frame
        return free, start, goal

    def _side(self, seed: int) -> int | None:
        """The side of training seed `seed`'s maze under `min_train_size` or `max_train_size`
        (None: the test mazes' size)."""
        lo, hi = self.train_seeds
        if not (self.min_train_size or self.max_train_size) or not lo <= seed < hi:
            return None
        smallest = self.min_train_size or max(self.rows, self.cols)
        sides = np.arange(smallest, max(self.frame) + 1)
        if self.maze_family != "random":
            sides = sides[sides % 2 == 1]
        return int(np.random.default_rng([seed, 2]).choice(sides))

    def smallest_side(self) -> int | None:
        """The smallest side a training draw may have now: `min_train_size`, growing linearly
        to `final_min_train_size` over the copy's first `curriculum_episodes` draws."""
        first, last = self.min_train_size, self.final_min_train_size
        if last is None:
            return first
        done = min(1.0, self.draws / self.curriculum_episodes) if self.curriculum_episodes else 1.0
        return int(first + (last - first) * done)

    def maze(self, seed: int) -> DrawnMaze:
        """The maze of `seed` as a finite world."""
        if seed in self._cache:
            return self._cache[seed]
        layout = self._test_layouts.pop(seed, None)
        free, start, goal = layout if layout is not None else self._layout(seed)
        source = f"mazes:{self.mazes} seed {seed}"
        world = DrawnMaze(free, start, goal, source, self.rewards, self.cap)
        lo, hi = self.train_seeds
        if hi - lo <= CACHE_MAZES or self.test_seeds[0] <= seed < self.test_seeds[1]:
            self._cache[seed] = world
        return world

    def test_mazes(self) -> list[DrawnMaze]:
        if self._test is None:
            self._test = [self.maze(s) for s in range(*self.test_seeds)]
        return self._test

    def score_on_training_mazes(self, n: int) -> None:
        """Make the first `n` training seeds' mazes, as training draws them (sizes included),
        the test set: to score a run on its own pool of training mazes. For a scoring copy of
        the world only; it no longer has a held-out test set."""
        lo = self.train_seeds[0]
        self.test_seeds = (lo, lo + n)
        self._test = [self.maze(seed) for seed in range(lo, lo + n)]

    def draw(self, rng: np.random.Generator) -> tuple[int, DrawnMaze]:
        """A training seed and its maze, whose layout is none of the test mazes'."""
        smallest = self.smallest_side()
        for _ in range(REDRAWS):
            seed = int(rng.integers(*self.train_seeds))
            while smallest is not None and self._side(seed) < smallest:  # the curriculum's
                seed = int(rng.integers(*self.train_seeds))  # (some seed is that large: init)
            world = self.maze(seed)
            if world.grid.free.tobytes() not in self.test_layouts:
                return seed, world
        raise InputError(
            f"mazes:{self.mazes}: {REDRAWS} training draws in a row were test mazes; the family "
            "has too few distinct mazes for this split (fewer test_seeds or a larger size)"
        )

    def split(self) -> dict:
        """The train/test split, as `config.yml` records it."""
        return {
            "train_seeds": list(self.train_seeds),
            "test_seeds": list(self.test_seeds),
            "test_mazes": self.test_seeds[1] - self.test_seeds[0],
            "disjoint": "seed ranges, and layouts: a training draw that is a test maze is redrawn",
        }

    def properties(self) -> dict[str, int]:
        """What presets may match on: the size of the family's mazes."""
        return {"rows": self.rows, "cols": self.cols}

    # --- observations ------------------------------------------------------------------------
    def observe(self, world: DrawnMaze, s: int) -> np.ndarray:
        """The image of the agent in state `s` of `world` (the whole maze or the view)."""
        r, c = world.model.cells[s]
        if self.view is None:
            image = world.static.copy()
            image[AGENT, r, c] = 1.0
            return image
        half = self.view // 2
        image = np.zeros((3, self.view, self.view), dtype=np.float32)
        image[WALL] = 1.0
        rows, cols = world.grid.shape
        r0, r1 = max(r - half, 0), min(r + half + 1, rows)
        c0, c1 = max(c - half, 0), min(c + half + 1, cols)
        window = world.static[:, r0:r1, c0:c1]
        image[:, r0 - r + half : r1 - r + half, c0 - c + half : c1 - c + half] = window
        image[AGENT, half, half] = 1.0
        return image

    # --- the Gymnasium API -------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "maze_seed" in options:
            self.maze_seed = int(options["maze_seed"])
            self.world = self.maze(self.maze_seed)
        else:
            self.maze_seed, self.world = self.draw(self.np_random)
            self.draws += 1
        self.s, self.elapsed = int(self.world.model.starts[0]), 0
        return self.observe(self.world, self.s), self._info()

    def step(self, action: int):
        model = self.world.model
        s_next, reward, terminated = model.step(self.s, int(action))
        self.s, terminated = int(s_next), bool(terminated)
        self.elapsed += 1
        truncated = not terminated and self.elapsed >= self.world.max_episode_steps
        return self.observe(self.world, self.s), float(reward), terminated, truncated, self._info()

    def _info(self) -> dict:
        world = self.world
        return {
            "maze_seed": self.maze_seed,
            "cell": world.model.cell(self.s),
            "optimal_steps": int(world.distances[world.model.starts[0]]),
        }

    def render(self):
        self.world.s = self.s
        self.world.render_mode = self.render_mode
        return self.world.render()
