"""`mazes:<family>-<rows>x<cols>`: a new maze each reset, a disjoint fixed test set, its BFS
optima, the evaluator over it, the split in config.yml, and the value-propagation network."""

from __future__ import annotations

import json
from collections import deque
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

import envs
from agents.cli import evaluate, train
from agents.deep.value_propagation import ValuePropagation
from envs.evaluation import world_evaluator, world_optimum
from envs.family_evaluation import mosaic
from envs.generators import perfect_maze
from envs.grid import DELTAS
from envs.maze_family import TRAIN_START
from safeio.errors import InputError
from tests.conftest import run_here


def bfs(free: np.ndarray, goal) -> dict:
    """Steps from every free cell to `goal`, by breadth-first search over the four moves."""
    dist = {tuple(goal): 0}
    queue = deque([tuple(goal)])
    while queue:
        r, c = queue.popleft()
        for dr, dc in DELTAS:
            n = (r + dr, c + dc)
            inside = 0 <= n[0] < free.shape[0] and 0 <= n[1] < free.shape[1]
            if inside and free[n] and n not in dist:
                dist[n] = dist[(r, c)] + 1
                queue.append(n)
    return dist


def cells_of(obs: np.ndarray) -> tuple[np.ndarray, tuple, tuple]:
    """(free mask, agent cell, goal cell) read back from a full-view image."""
    agent = tuple(int(x) for x in np.argwhere(obs[2] == 1)[0])
    goal = tuple(int(x) for x in np.argwhere(obs[1] == 1)[0])
    return obs[0] == 0, agent, goal


def oracle(obs_batch: np.ndarray) -> np.ndarray:
    """An optimal action for each image, by BFS from the goal written above."""
    actions = []
    for obs in obs_batch:
        free, agent, goal = cells_of(obs)
        dist = bfs(free, goal)
        for a, (dr, dc) in enumerate(DELTAS):
            n = (agent[0] + dr, agent[1] + dc)
            if dist.get(n, -1) == dist[agent] - 1:
                actions.append(a)
                break
    return np.array(actions)


def test_each_reset_draws_a_maze_seeded_runs_draw_the_same():
    env = envs.make("mazes:perfect-9x9")
    layouts = []
    for k in range(20):
        obs, info = env.reset(seed=100 + k if k == 0 else None)
        free, agent, goal = cells_of(obs)
        assert obs.shape == (3, 9, 9) and obs.dtype == np.float32
        assert info["cell"] == agent and agent != goal and free[agent] and free[goal]
        assert info["optimal_steps"] == bfs(free, goal)[agent]
        # The layout is the generator's for the drawn seed.
        assert (free == perfect_maze(9, 9, seed=info["maze_seed"])).all()
        layouts.append(free.tobytes())
    assert len(set(layouts)) > 15
    again = envs.make("mazes:perfect-9x9")
    first, _ = again.reset(seed=100)
    assert (first == env.reset(seed=100)[0]).all()


def test_no_training_draw_is_a_test_maze():
    # 7x7 perfect mazes (4 x 4 cells): the DFS makes few hundred layouts, so seeds collide
    # often; the 100 test seeds hold 86 of them, and training must never see one.
    env = envs.make("mazes:perfect-7x7")
    test_layouts = {perfect_maze(7, 7, seed=s).tobytes() for s in range(100)}
    seeds = range(TRAIN_START, TRAIN_START + 500)
    colliding = sum(perfect_maze(7, 7, seed=s).tobytes() in test_layouts for s in seeds)
    assert colliding > 50  # so the check below means something
    env.reset(seed=0)
    drawn = set()
    for _ in range(2000):
        obs, info = env.reset()
        free = obs[0] == 0
        assert free.tobytes() not in test_layouts
        assert not 0 <= info["maze_seed"] < 100
        drawn.add(free.tobytes())
    assert len(drawn) > 50  # it did draw many mazes, just not those
    # A family with fewer layouts than the test set holds: refused, not an endless redraw.
    with pytest.raises(InputError, match="too few distinct mazes"):
        envs.make("mazes:perfect-5x5")


def test_a_pool_of_n_mazes_and_the_split_checks():
    env = envs.make("mazes:perfect-9x9", train_seeds=5, test_seeds=[0, 20])
    env.reset(seed=0)
    seeds = {env.reset()[1]["maze_seed"] for _ in range(200)}
    assert seeds == set(range(TRAIN_START, TRAIN_START + 5))
    assert env.unwrapped.split()["train_seeds"] == [TRAIN_START, TRAIN_START + 5]
    assert env.unwrapped.split()["test_mazes"] == 20
    bad = [
        ("mazes:perfect-9x9", {"train_seeds": [50, 200]}),  # overlaps the default [0, 100)
        ("mazes:perfect-9x9", {"test_seeds": [5, 5]}),
        ("mazes:perfect-9x9", {"train_seeds": -1}),
        ("mazes:perfect-9x9", {"train_seeds": "many"}),
        ("mazes:perfect-9x9", {"view": 4}),
        ("mazes:perfect-9x9", {"placement": "anywhere"}),
        ("mazes:perfect-8x9", {}),
        ("mazes:hexagon-9x9", {}),
        ("mazes:perfect-9", {}),
        ("mazes:", {}),
    ]
    for spec, kwargs in bad:
        with pytest.raises(InputError):
            envs.make(spec, **kwargs)


def test_the_optimum_is_the_bfs_of_each_test_maze():
    env = envs.make("mazes:prim-11x11", test_seeds=[0, 30])
    opt = world_optimum(env)
    assert opt["maze_seeds"] == list(range(30))
    for k, maze in enumerate(env.unwrapped.test_mazes()):
        free = maze.grid.free
        assert bfs(free, opt["goals"][k])[tuple(opt["starts"][k])] == opt["optimal_steps"][k]


def test_the_evaluator_scores_every_test_maze_from_its_start():
    env = envs.make("mazes:perfect-11x11", test_seeds=[0, 40])
    score = world_evaluator(env)
    best = score(oracle)
    assert best["success_rate"] == best["optimality_ratio"] == 1.0
    assert best["percent_of_optimal"] == 100.0 and best["n_mazes"] == 40
    assert best["mean_return"] == pytest.approx(best["optimal_return"])
    # Optimal but on the test maze of seed 0, where it walks into the wall it faces: it stays
    # in place, a loop the evaluator stops at once and scores as the rollout to the cap.
    first = env.unwrapped.test_mazes()[0]
    start_image = env.unwrapped.observe(first, first.model.starts[0])

    def all_but_one(batch):
        actions = oracle(batch)
        for k, obs in enumerate(batch):
            if (obs == start_image).all():
                free, (r, c), _ = cells_of(obs)
                blocked = [
                    a
                    for a, (dr, dc) in enumerate(DELTAS)
                    if not (0 <= r + dr < 11 and 0 <= c + dc < 11 and free[r + dr, c + dc])
                ]
                actions[k] = blocked[0]
        return actions

    one_off = score(all_but_one)
    assert one_off["success_rate"] == pytest.approx(39 / 40)
    assert one_off["optimality_ratio"] == pytest.approx(39 / 40)
    cap = first.max_episode_steps
    steps = np.array(world_optimum(env)["optimal_steps"], dtype=float)
    expected = 100 * steps.sum() / (steps.sum() - steps[0] + cap)
    assert one_off["percent_of_optimal"] == pytest.approx(expected)
    step = -0.1 / 121
    assert one_off["mean_return"] == pytest.approx(
        (best["mean_return"] * 40 - world_optimum(env)["optimal_return"][0] + step * cap) / 40
    )


def test_the_partial_view_is_a_window_around_the_agent():
    full = envs.make("mazes:perfect-9x9")
    part = envs.make("mazes:perfect-9x9", view=5)
    obs_full, _ = full.reset(seed=3)
    obs_part, _ = part.reset(seed=3)
    assert obs_part.shape == (3, 5, 5) and obs_part[2, 2, 2] == 1 and obs_part[2].sum() == 1
    _, (r, c), _ = cells_of(obs_full)
    for dr in range(-2, 3):
        for dc in range(-2, 3):
            rr, cc = r + dr, c + dc
            inside = 0 <= rr < 9 and 0 <= cc < 9
            wall = obs_full[0, rr, cc] if inside else 1.0
            goal = obs_full[1, rr, cc] if inside else 0.0
            assert obs_part[0, dr + 2, dc + 2] == wall and obs_part[1, dr + 2, dc + 2] == goal


def test_value_propagation_can_hold_the_optimal_policy():
    """Weights set by hand (propagate 0.95 on free cells, nothing through walls) make the
    network's greedy step the BFS's on every test maze: what PPO and DQN have to learn."""
    env = envs.make("mazes:perfect-15x15", test_seeds=[0, 30])
    net = ValuePropagation(env.observation_space)
    with torch.no_grad():
        net.propagation.weight.zero_()
        net.propagation.weight[0, 0, 1, 1] = -40.0  # the wall channel at the cell itself
        net.propagation.bias.fill_(3.0)

    def greedy(batch):
        with torch.no_grad():
            features = net(torch.as_tensor(batch))
        return features[:, 1:].argmax(1).numpy()

    assert world_evaluator(env)(greedy)["optimality_ratio"] == 1.0
    # The features: the distance to the goal in steps, then +1 for the step that gets closer.
    maze = env.unwrapped.test_mazes()[0]
    obs = env.unwrapped.observe(maze, maze.model.starts[0])[None]
    features = net(torch.as_tensor(obs))[0].detach().numpy()
    assert features[0] == pytest.approx(maze.distances[maze.model.starts[0]], rel=1e-4)
    assert features[1:].max() == pytest.approx(1.0, rel=1e-4)
    # Stopping once the values settle gives the result of every round.
    net.exhaustive = True
    assert torch.equal(net(torch.as_tensor(obs)), torch.as_tensor(features[None]))


def test_train_and_evaluate_on_a_maze_family(tmp_path: Path, capsys):
    run_dir = tmp_path / "run"
    argv = ["--algo", "ppo", "--env", "mazes:perfect-7x7", "--timesteps", "256"]
    argv += ["--hp", "n_envs=2", "--hp", "n_steps=64", "--hp", "batch_size=64"]
    argv += ["--hp", "env.test_seeds=[0, 10]", "--hp", "eval_every=128"]
    assert train.main([*argv, "--run-dir", str(run_dir)]) == 0
    config = yaml.safe_load((run_dir / "config.yml").read_text())
    assert config["split"]["test_seeds"] == [0, 10]
    assert config["split"]["train_seeds"][0] >= 10
    assert config["hyperparams"]["image_net"] == "vprop"  # the preset for maze families
    # and its frame for small mazes: training mazes of 5 to 11 a side, the 7x7 tests walled in
    assert config["env_kwargs"]["min_train_size"] == 5
    assert config["env_kwargs"]["max_train_size"] == 11
    capsys.readouterr()
    assert evaluate.main([str(run_dir), "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["n_mazes"] == 10
    assert {"success_rate", "optimality_ratio", "percent_of_optimal"} <= set(metrics)
    png = tmp_path / "policy.png"
    assert evaluate.main([str(run_dir), "--render", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert evaluate.main([str(run_dir), "--export", str(tmp_path / "export")]) == 0
    meta = json.loads((tmp_path / "export" / "policy.json").read_text())
    assert (meta["observation"]["type"], meta["observation"]["shape"]) == ("image", [3, 11, 11])


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--algo", "q", "--env", "mazes:perfect-7x7"], "needs a world with discrete states"),
        (["--algo", "ppo", "--env", "mazes:perfect-7x7", "--hp", "obs=onehot"], "an image"),
        (["--algo", "ppo", "--env", "mazes:perfect-7x8"], "odd rows and cols"),
        (["--algo", "ppo", "--env", "mazes:perfect-7x7", "--hp", "env.train_seeds=[0, 5]"],
         "overlaps"),
    ],
)  # fmt: skip
def test_bad_maze_family_input_is_one_error_line(argv, message, capsys, tmp_path):
    result = run_here(train.main, capsys, *argv, "--run-dir", str(tmp_path / "run"))
    assert result.returncode == 2 and message in result.stderr
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: ")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("map_sees_agent", [True, False])
def test_value_propagation_gradient_is_autograd_through_the_rounds(map_sees_agent):
    """`LogValuesAt`'s backward (following each cell's chain of best neighbours) against
    autograd through every round (`exhaustive`): the same features, the same gradients. With
    `map_sees_agent=False` the rounds run once per distinct maze (6 here, for 90 images)
    instead of once per image: the same numbers again."""
    env = envs.make("mazes:perfect-15x15", test_seeds=[0, 6])
    world = env.unwrapped
    torch.manual_seed(0)
    net = ValuePropagation(env.observation_space, map_sees_agent=map_sees_agent)
    with torch.no_grad():  # walls that half block: long chains and some through walls
        net.propagation.weight.mul_(3.0)
        net.propagation.weight[0, 0, 1, 1] -= 4.0
    obs = torch.as_tensor(
        np.stack([world.observe(m, s) for m in world.test_mazes() for s in range(0, 100, 7)])
    )
    mix = torch.arange(1.0, 6.0)
    grads = []
    for exhaustive in (False, True):
        net.exhaustive = exhaustive
        net.zero_grad()
        features = net(obs)
        (features * mix).sum().backward()
        grads.append((features.detach(), net.propagation.weight.grad.clone()))
    (f_fast, g_fast), (f_slow, g_slow) = grads
    assert torch.equal(f_fast, f_slow)
    assert g_slow.abs().max() > 1.0
    torch.testing.assert_close(g_fast, g_slow, rtol=1e-4, atol=1e-3 * g_slow.abs().max().item())


def test_value_propagation_reuses_its_rounds_only_for_the_same_map():
    """The settled rounds kept from the last call serve an equal map and goal, and a changed
    weight, maze or goal gets fresh ones: each answer equals a network's that keeps nothing."""
    env = envs.make("mazes:perfect-15x15", test_seeds=[0, 6])
    world = env.unwrapped
    torch.manual_seed(0)
    net = ValuePropagation(env.observation_space, map_sees_agent=False)
    fresh = ValuePropagation(env.observation_space, map_sees_agent=False)
    mazes = world.test_mazes()
    one = torch.as_tensor(np.stack([world.observe(mazes[0], s) for s in range(0, 60, 7)]))
    other = torch.as_tensor(np.stack([world.observe(mazes[1], s) for s in range(0, 60, 7)]))

    def same_as_fresh(obs):
        fresh.load_state_dict(net.state_dict())
        fresh._last_settled = None
        got = net(obs)
        assert torch.equal(got, fresh(obs))
        return got

    first = same_as_fresh(one)
    kept = net._last_settled[2]
    assert torch.equal(same_as_fresh(one), first) and net._last_settled[2] is kept  # reused
    same_as_fresh(other)  # another maze
    assert net._last_settled[2] is not kept
    with torch.no_grad():
        net.propagation.weight[0, 0, 1, 1] -= 2.0  # a changed weight: walls cost more
    changed = same_as_fresh(one)
    assert not torch.equal(changed, first)


def drawn_sides(env, n: int) -> set[int]:
    """The sides of `n` training draws, each checked to be its seed's perfect maze of that size
    walled into the frame's top-left corner, with the BFS optimum from its start."""
    env.reset(seed=0)
    sides = set()
    for _ in range(n):
        obs, info = env.reset()
        free, agent, goal = cells_of(obs)
        rows = int(np.flatnonzero(free.any(1)).max()) + 1
        cols = int(np.flatnonzero(free.any(0)).max()) + 1
        side = max(rows, cols)
        sides.add(side)
        assert (free[:side, :side] == perfect_maze(side, side, seed=info["maze_seed"])).all()
        assert not free[side:].any() and not free[:, side:].any()
        assert info["optimal_steps"] == bfs(free, goal)[agent]
    return sides


def test_a_curriculum_draws_smaller_mazes_into_the_full_frame():
    env = envs.make("mazes:perfect-15x15", min_train_size=5, test_seeds=[0, 10])
    assert drawn_sides(env, 200) == {5, 7, 9, 11, 13, 15}
    assert all(m.grid.free.shape == (15, 15) and m.grid.free[14].any()
               for m in env.unwrapped.test_mazes())  # fmt: skip
    with pytest.raises(InputError, match="larger than the mazes"):
        envs.make("mazes:perfect-15x15", min_train_size=17)


def test_a_larger_training_frame_trains_on_larger_mazes_and_tests_the_same_mazes_padded():
    small = envs.make("mazes:perfect-9x9", test_seeds=[0, 10]).unwrapped
    env = envs.make("mazes:perfect-9x9", max_train_size=13, test_seeds=[0, 10])
    assert env.observation_space.shape == (3, 13, 13)
    for plain, padded in zip(small.test_mazes(), env.unwrapped.test_mazes(), strict=True):
        # The same 9x9 test maze, walled into the 13x13 frame's top-left corner, and the same
        # optimum from its start.
        free = padded.grid.free
        assert (free[:9, :9] == plain.grid.free).all() and not free[9:].any()
        assert not free[:, 9:].any()
        assert padded.distances[padded.model.starts[0]] == plain.distances[plain.model.starts[0]]
    assert drawn_sides(env, 120) == {9, 11, 13}  # from the test mazes' side (no min_train_size)
    # `--render` draws the test mazes, not the frame around them.
    assert np.array_equal(mosaic(env, n=4), mosaic(small, n=4))
    with_min = envs.make("mazes:perfect-9x9", max_train_size=13, min_train_size=5,
                         test_seeds=[0, 10]).unwrapped  # fmt: skip
    assert {with_min._side(s) for s in range(TRAIN_START, TRAIN_START + 200)} == {5, 7, 9, 11, 13}
    # A pool run scored on its own mazes: each as training drew it, its size included.
    pool = envs.make("mazes:perfect-9x9", max_train_size=13, min_train_size=5, train_seeds=6,
                     test_seeds=[0, 10]).unwrapped  # fmt: skip
    drawn = {pool.reset()[1]["maze_seed"]: pool.world.grid.free.copy() for _ in range(60)}
    assert sorted(drawn) == list(range(TRAIN_START, TRAIN_START + 6))
    pool.score_on_training_mazes(6)
    assert all((m.grid.free == drawn[TRAIN_START + i]).all()
               for i, m in enumerate(pool.test_mazes()))  # fmt: skip
    assert len(world_optimum(pool)["optimal_steps"]) == 6
    with pytest.raises(InputError, match="max_train_size=7: smaller than the mazes"):
        envs.make("mazes:perfect-9x9", max_train_size=7)
    envs.make("mazes:perfect-9x9", max_train_size=13, min_train_size=11, final_min_train_size=13)
    with pytest.raises(InputError, match="final_min_train_size=15"):
        envs.make("mazes:perfect-9x9", max_train_size=13, min_train_size=5, final_min_train_size=15)


def test_a_growing_curriculum_ends_on_full_size_mazes_and_keeps_each_seeds_maze():
    kw = dict(min_train_size=5, test_seeds=[0, 10])
    grown = envs.make("mazes:perfect-15x15", final_min_train_size=13, curriculum_episodes=20, **kw)
    fixed = envs.make("mazes:perfect-15x15", **kw).unwrapped
    grown.reset(seed=0)
    for k in range(1, 61):
        obs, info = grown.reset()
        free = cells_of(obs)[0]
        side = int(np.flatnonzero(free.any(1)).max()) + 1
        # After k draws (the seeded reset's and k - 1 here) the smallest side admitted is
        # 5 + (13 - 5) k / 20, rounded down, 13 from the 20th; a seed's maze is the one the
        # fixed curriculum gives it (sizes belong to seeds).
        assert side >= int(5 + (13 - 5) * min(1.0, k / 20))
        assert (free == fixed.maze(info["maze_seed"]).grid.free).all()
        if k >= 20:
            assert side in (13, 15)
    assert grown.unwrapped.draws == 61
    for bad in (dict(final_min_train_size=4), dict(final_min_train_size=17)):
        with pytest.raises(InputError, match="final_min_train_size"):
            envs.make("mazes:perfect-15x15", **kw, **bad)
    with pytest.raises(InputError, match="final_min_train_size"):
        envs.make("mazes:perfect-15x15", final_min_train_size=9)  # no min_train_size
    with pytest.raises(InputError, match="curriculum_episodes=5: needs final_min_train_size"):
        envs.make("mazes:perfect-15x15", min_train_size=5, curriculum_episodes=5)
    # A pool of training mazes none of them that large: refused at once, not mid-training.
    assert fixed._side(TRAIN_START) == 5
    with pytest.raises(InputError, match="no training maze of train_seeds"):
        envs.make("mazes:perfect-15x15", train_seeds=1, final_min_train_size=7, **kw)
    pool = envs.make("mazes:perfect-15x15", train_seeds=3, final_min_train_size=15, **kw)
    assert all(pool.reset()[1]["maze_seed"] == TRAIN_START + 1 for _ in range(5))  # side 15


def test_a_resumed_run_goes_on_from_its_curriculum():
    from agents.deep.sb3 import PPOLearner

    env = envs.make("mazes:perfect-9x9", min_train_size=5, final_min_train_size=9,
                    curriculum_episodes=10, test_seeds=[0, 2])  # fmt: skip
    hp = {"obs": "image", "n_envs": 3, "policy_kwargs": {"net_arch": []}}
    learner = PPOLearner(env, hp, 0)
    learner.restore_world_progress(31)
    assert [w.draws for w in learner.worlds] == [10, 10, 10]
    assert all(w.smallest_side() == 9 for w in learner.worlds)


def test_ppo_over_value_propagation_reads_steps_for_actions_and_distance_for_value():
    """PPO's heads over ValuePropagation: the action logits move with the step features only,
    the value with the distance only (agents/deep/value_propagation.py `SplitHeads`); DQN's Q-values
    need both, so its network reads all five."""
    from agents.deep.sb3 import DQNLearner, PPOLearner

    env = envs.make("mazes:perfect-7x7", test_seeds=[0, 2])
    hp = {"obs": "image", "image_net": "vprop", "policy_kwargs": {"net_arch": []}}
    policy = PPOLearner(env, hp, 0).model.policy
    torch.manual_seed(0)
    features = torch.rand(6, 5) * 4
    far = features.clone()
    far[:, 0] += 100.0  # the distance alone changes
    turned = features.clone()
    turned[:, 1:] = features[:, [2, 3, 4, 1]]  # the steps alone change
    heads = policy.mlp_extractor
    with torch.no_grad():
        logits = [policy.action_net(heads.forward_actor(f)) for f in (features, far, turned)]
        values = [policy.value_net(heads.forward_critic(f)) for f in (features, far, turned)]
    assert torch.equal(logits[0], logits[1]) and not torch.equal(logits[0], logits[2])
    assert torch.equal(values[0], values[2]) and not torch.equal(values[0], values[1])
    assert policy.action_net.in_features == 4 and policy.value_net.in_features == 1
    q_net = DQNLearner(env, hp, 0).model.q_net.q_net
    assert q_net[0].in_features == 5
