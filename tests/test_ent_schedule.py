"""PPO's entropy coefficient on a schedule over env steps (`ent_coef_schedule`, issue 38 item
5; agents/schedules.py `EntropySchedule`): the coefficient each update trains with, against a
hand computation; off by default; a bad decay refused before anything is built."""

from __future__ import annotations

import pytest
from stable_baselines3 import PPO

import envs
from agents import ALGOS
from safeio.errors import InputError

SMALL = {"n_envs": 2, "n_steps": 16, "batch_size": 32, "n_epochs": 1, "ent_coef": 0.01}


def coefficients(monkeypatch, hyperparams: dict, steps: int) -> list[tuple[int, float]]:
    """(env steps so far, ent_coef) at each of PPO's updates over `steps` steps."""
    learner = ALGOS["ppo"](envs.make("maze:regular-3x3"), hyperparams, 0)
    seen, train = [], PPO.train

    def spy(model) -> None:
        seen.append((model.num_timesteps, model.ent_coef))
        train(model)

    monkeypatch.setattr(PPO, "train", spy)
    learner.model.learn(total_timesteps=steps)
    return seen


def test_linear_reaches_the_end_after_decay_steps(monkeypatch):
    hp = {**SMALL, "ent_coef_schedule": "linear", "ent_coef_end": 0.002, "ent_coef_decay": 64}
    # 32 steps per update (2 copies x 16); 0.01 + (0.002 - 0.01) * steps / 64, then 0.002
    expected = [(32, 0.006), (64, 0.002), (96, 0.002), (128, 0.002)]
    seen = coefficients(monkeypatch, hp, 128)
    assert [s for s, _ in seen] == [s for s, _ in expected]
    assert [c for _, c in seen] == pytest.approx([c for _, c in expected], abs=1e-12)


def test_exponential_per_step(monkeypatch):
    hp = {**SMALL, "ent_coef_schedule": "exponential", "ent_coef_decay": 0.99}
    seen = coefficients(monkeypatch, hp, 96)
    assert [c for _, c in seen] == pytest.approx([0.01 * 0.99**s for s in (32, 64, 96)])


def test_constant_by_default_leaves_sb3_alone(monkeypatch):
    seen = coefficients(monkeypatch, SMALL, 96)
    assert [c for _, c in seen] == [0.01, 0.01, 0.01]
    learner = ALGOS["ppo"](envs.make("maze:regular-3x3"), SMALL, 0)
    assert learner.model.ent_coef_at is None


@pytest.mark.parametrize(
    "hp, says",
    [
        ({"ent_coef_schedule": "linear", "ent_coef_decay": 0}, "ent_coef_decay=0"),
        ({"ent_coef_schedule": "cosine"}, "ent_coef_schedule"),
        ({"ent_coef_end": -0.1}, "ent_coef_end"),
    ],
)
def test_bad_schedules_are_refused(hp, says):
    with pytest.raises(InputError, match=says):
        ALGOS["ppo"].check_hyperparams(hp)
