"""Network parts the SB3 adapter plugs into SB3's policies.

`GridCNN` reads the `image` encoding of a maze (`envs/observations.py`: channels walls, goals,
agent; rows x cols). SB3's own `NatureCNN` is built for 84 x 84 Atari frames: its 8 x 8 stride-4
first layer would shrink a 5 x 5 maze to nothing. Here every convolution is 3 x 3 with padding 1,
so the map keeps the maze's size and each layer widens what a cell sees by one cell.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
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
