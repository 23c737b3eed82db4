"""Network parts the SB3 adapter plugs into SB3's policies.

`GridCNN` reads the `image` encoding of a maze (`envs/observations.py`: channels walls, goals,
agent; rows x cols). SB3's own `NatureCNN` is built for 84 x 84 Atari frames: its 8 x 8 stride-4
first layer would shrink a 5 x 5 maze to nothing. Here every convolution is 3 x 3 with padding 1,
so the map keeps the maze's size and each layer widens what a cell sees by one cell.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.dqn.policies import DQNPolicy, QNetwork
from torch import nn


class GridCNN(BaseFeaturesExtractor):
    """Two 3 x 3 convolutions (same padding, ReLU), then a linear layer to `features_dim`."""

    def __init__(
        self, observation_space: gym.spaces.Box, features_dim: int = 64, channels: int = 16
    ):
        super().__init__(observation_space, features_dim)
        n_in, rows, cols = observation_space.shape
        self.cnn = nn.Sequential(
            nn.Conv2d(n_in, channels, kernel_size=3, padding=1),
            nn.ReLU(),
            nn.Conv2d(channels, channels, kernel_size=3, padding=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        self.linear = nn.Sequential(nn.Linear(channels * rows * cols, features_dim), nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.linear(self.cnn(observations))


# --- the one-hot state as a lookup ---------------------------------------------------------------
# SB3 one-hot encodes a Discrete observation and multiplies it by the first layer's weights: for a
# 61x61 maze a [batch, 1,982] float matrix built and multiplied in every forward pass. Profiled
# (cProfile, 60 s of the DQN preset on the 61x61 block maze of benchmarks/scale.py), building
# and multiplying it took 22 of the 55 s spent in updates. The product of a one-hot row and a
# matrix is the matrix's column: the policies below read that column instead, the same numbers
# (forward bit for bit; gradients summed in another order) with the same parameters under the
# same names, so checkpoints and exports do not change. That DQN run: 1,375 -> 2,976 steps/s.


class OneHotLinear(nn.Module):
    """`linear(one_hot(index))` as a lookup: the `nn.Linear`'s own weight and bias (the same
    Parameter objects, so an optimizer built on them goes on working), fed a state index."""

    def __init__(self, linear: nn.Linear):
        super().__init__()
        self.weight, self.bias = linear.weight, linear.bias

    def forward(self, index: torch.Tensor) -> torch.Tensor:
        out = nn.functional.embedding(index, self.weight.t())
        return out if self.bias is None else out + self.bias


def state_index(obs: torch.Tensor) -> torch.Tensor:
    """A batch of Discrete observations ([batch] or the replay buffer's [batch, 1]) as indices."""
    return obs.long().reshape(-1)


def first_linear_as_lookup(head: nn.Sequential | nn.Linear) -> nn.Module:
    """`head` with the layer that reads the one-hot state replaced by its lookup."""
    if isinstance(head, nn.Linear):
        return OneHotLinear(head)
    head[0] = OneHotLinear(head[0])
    return head


class StateIndexFeatures(BasePolicy):
    """The features of a Discrete observation are its index, not SB3's one-hot: a base placed
    after an SB3 policy class, so that the class's own `super().extract_features` calls (PPO's
    `predict_values` and `get_distribution` make them) land here too."""

    def extract_features(self, obs, features_extractor=None) -> torch.Tensor:
        return state_index(obs)


class IndexQNetwork(QNetwork, StateIndexFeatures):
    """SB3's Q-network on a Discrete observation, reading the first layer's column."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.q_net = first_linear_as_lookup(self.q_net)


class IndexDQNPolicy(DQNPolicy):
    """`MlpPolicy` of DQN for a Discrete observation, with `IndexQNetwork`s."""

    def make_q_net(self) -> QNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return IndexQNetwork(**net_args).to(self.device)


class IndexActorCriticPolicy(ActorCriticPolicy, StateIndexFeatures):
    """`MlpPolicy` of PPO for a Discrete observation: on each path (actor, critic) the first
    linear layer, a hidden one or the output where `net_arch` is empty, reads its column."""

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)  # SB3's layers, initialization and optimizer
        mlp = self.mlp_extractor
        if len(mlp.policy_net) > 0:
            mlp.policy_net = first_linear_as_lookup(mlp.policy_net)
        else:
            self.action_net = first_linear_as_lookup(self.action_net)
        if len(mlp.value_net) > 0:
            mlp.value_net = first_linear_as_lookup(mlp.value_net)
        else:
            self.value_net = first_linear_as_lookup(self.value_net)
