"""`ValuePropagation`: a features extractor that plans on the maze image (`mazes:` worlds).

Max-propagation of the goal's value, after VProp/MVProp (Nardelli et al. 2018, "Value
Propagation Networks"); why this form and what was measured: envs/GENERALIZATION.md.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
from torch import nn

FLOOR = 1e-30  # log v is taken of at least this (a cell the rounds did not reach)


def neighbours(x: torch.Tensor) -> list[torch.Tensor]:
    """x's value at each cell's N, E, S, W neighbour (0 beyond the grid), x [..., rows, cols]."""
    padded = nn.functional.pad(x, (1, 1, 1, 1))
    rows, cols = x.shape[-2:]
    return [
        padded[..., 0:rows, 1 : cols + 1],  # north: the row above
        padded[..., 1 : rows + 1, 2 : cols + 2],  # east
        padded[..., 2 : rows + 2, 1 : cols + 1],  # south
        padded[..., 1 : rows + 1, 0:cols],  # west
    ]


def propagate(p: torch.Tensor, goal: torch.Tensor, rounds: int, settle: bool) -> torch.Tensor:
    """From `v = goal`, rounds of `v[c] = max(v[c], p[c] * max of v over c's 4 neighbours)`;
    `settle`: stop once `v` no longer changes (it only grows, and the same maxima give the same
    floats, so the result is that of all the rounds)."""
    v = goal
    for _ in range(rounds):
        north, east, south, west = neighbours(v)
        new = torch.maximum(
            v, p * torch.maximum(torch.maximum(north, south), torch.maximum(east, west))
        )
        if settle and torch.equal(new, v):
            break
        v = new
    return v


def settle(log_p: torch.Tensor, goal: torch.Tensor, rounds: int) -> tuple[torch.Tensor, ...]:
    """The settled rounds from `log_p` and `goal` (one map each per maze): the values `v`, each
    cell's best neighbour as a flat index (its parent on the chain to a goal) and where the
    chains end (a goal, or a cell the rounds did not reach)."""
    maps, _, rows, cols = log_p.shape
    with torch.no_grad():
        v = propagate(log_p.exp(), goal, rounds, settle=True)
        flat = v.reshape(maps, -1)
        offers = torch.stack(neighbours(v), 0).reshape(4, maps, -1)
        best = offers.argmax(0)
        index = torch.arange(rows * cols).reshape(rows, cols)
        steps = torch.stack([index - cols, index + 1, index + cols, index - 1]).reshape(4, -1)
        parent = steps.gather(0, best).clamp(0, rows * cols - 1)  # (clamped: never used)
        source = (goal.reshape(maps, -1) > 0) | (flat <= FLOOR)
    return v, parent, source


class LogValuesAt(torch.autograd.Function):
    """log v at given cells, v = `propagate(exp(log_p), goal)`, with a cheap exact gradient.

    `log_p` holds one map per distinct maze, `settled` is `settle(log_p, goal, rounds)` of
    them; `which[i]` is the map of row i of `cells`. (The input is log p, not p: the gradient
    is taken with respect to it, so a cell whose p rounds to 0, a wall of a large cost, divides
    nothing by 0.)

    Autograd through the rounds records ~10 operations per round (184 rounds on a 21x21 maze).
    At the fixed point each reached cell's value is `p[c] * v[parent(c)]`, its best neighbour's,
    down to a goal (v = 1), so `log v[c]` is the sum of `log p` along that chain: the gradient
    with respect to `log p` is 1 on the chain's cells. The backward pass follows the chains of
    the few cells asked for (`cells`: flat indices, -1 for outside the grid) instead of
    replaying the rounds; ties between neighbours take the first, N, E, S, W.
    """

    @staticmethod
    def forward(ctx, log_p, which, cells, rounds, settled):
        maps = log_p.shape[0]
        v, parent, source = settled  # settle(log_p, goal, rounds)
        with torch.no_grad():
            flat = v.reshape(maps, -1)
            inside = cells >= 0
            at = torch.where(inside, flat[which].gather(1, cells.clamp_min(0)), torch.zeros(()))
        ctx.save_for_backward(parent, source, which, cells, inside & (at > FLOOR))
        ctx.shape = log_p.shape
        ctx.rounds = rounds
        return torch.log(at.clamp_min(FLOOR))

    @staticmethod
    def backward(ctx, grad):
        parent, source, which, cells, live = ctx.saved_tensors
        grad_log_p = torch.zeros(ctx.shape[0], parent.shape[1])
        parent, source = parent[which], source[which]  # each row's own map
        rows = which[:, None].expand_as(cells)
        at = cells.clamp_min(0)
        live = live & ~source.gather(1, at)
        weight = torch.where(live, grad, torch.zeros(()))
        for _ in range(ctx.rounds):
            if not live.any():
                break
            grad_log_p.index_put_((rows[live], at[live]), weight[live], accumulate=True)
            at = parent.gather(1, at)
            live = live & ~source.gather(1, at)
        return grad_log_p.reshape(ctx.shape), None, None, None, None


class ValuePropagation(BaseFeaturesExtractor):
    """Plans on the maze image (channels walls, goal, agent) with learned parts.

    A 3 x 3 convolution of the image makes a propagation map `p` (a sigmoid, in (0, 1)); from
    `v = goal channel`, rounds of `v[c] = max(v[c], p[c] * max over c's 4 neighbours n of v[n])`
    (`propagate`). Where `p` is a discount on free cells and 0 on walls, `v` is the discount to
    the power of the distance to the goal. The features are that distance (log v at the agent
    over log p there) and, for the agent's four neighbours (N, E, S, W, the actions' order), the
    change of log v in the same unit, clipped to [-8, 8] (+1: a step closer): the policy's linear
    head learns to follow the largest, the value's to read the distance.

    `iterations` (default rows x cols, the most a path can take) bounds the rounds, which stop
    once `v` settles. `map_sees_agent=False`: the convolution reads only the walls and the goal,
    so every observation of one maze has the same map and the rounds run once per distinct maze
    in the batch (a rollout on one fixed maze: once), not once per observation.
    `exhaustive = True` runs every round with plain autograd operations, as an ONNX trace needs
    (the same features); otherwise `LogValuesAt` gives them with its cheaper gradient.
    """

    exhaustive = False

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        iterations: int = 0,
        map_sees_agent: bool = True,
    ):
        super().__init__(observation_space, features_dim=5)
        n_in, rows, cols = observation_space.shape
        self.iterations = int(iterations) or rows * cols
        self.map_sees_agent = bool(map_sees_agent)
        n_map = n_in if self.map_sees_agent else n_in - 1  # the channels before the agent's
        self.propagation = nn.Conv2d(n_map, 1, kernel_size=3, padding=1)
        # The prior to start from: values pass on everywhere (sigmoid(3) = 0.95); what blocks
        # them is left to learn. (PPO's policy initializes every layer again, orthogonally with
        # zero biases, so PPO starts from p = 0.5: every PPO measurement was made that way.)
        nn.init.constant_(self.propagation.bias, 3.0)
        self._last_settled: tuple | None = None  # (log_p, goal, settle's result): `settled`

    def maps(self, observations: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """The propagation maps as log p, the goal channels the rounds start from, and each
        observation's index into them: one map per observation, or, when the map does
        not see the agent, one per distinct maze of the batch."""
        batch = observations.shape[0]
        if self.map_sees_agent:
            mazes, which = observations, torch.arange(batch)
        elif self.exhaustive:  # (no `unique` in the traced graph)
            mazes, which = observations[:, :-1], torch.arange(batch)
        else:
            mazes, which = torch.unique(observations[:, :-1], dim=0, return_inverse=True)
        # log p itself, finite, not log(p), which is -inf where p rounds to 0 in float32.
        log_p = nn.functional.logsigmoid(self.propagation(mazes))
        return log_p, mazes[:, 1:2], which

    def log_values(self, log_p, goal, which, agent: torch.Tensor) -> torch.Tensor:
        """log v at the agent and its N, E, S, W neighbours, [batch, 5]."""
        if self.exhaustive:  # one map per observation (`which` is every row in order)
            v = propagate(log_p.exp(), goal, self.iterations, settle=False)
            around = [v, *neighbours(v)]
            at = torch.cat([(x * agent).sum((2, 3)) for x in around], 1)
            return torch.log(at.clamp_min(FLOOR))
        rows, cols = agent.shape[-2:]
        here = agent.reshape(agent.shape[0], -1).argmax(1)
        r, c = here // cols, here % cols
        cells = torch.stack([here, here - cols, here + 1, here + cols, here - 1], 1)
        outside = torch.stack(
            [torch.zeros_like(r, dtype=torch.bool), r == 0, c == cols - 1, r == rows - 1, c == 0], 1
        )
        cells = torch.where(outside, torch.full_like(cells, -1), cells)
        return LogValuesAt.apply(log_p, which, cells, self.iterations, self.settled(log_p, goal))

    def settled(self, log_p: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """`settle(log_p, goal)`, kept from the last call while its inputs are equal: between
        two gradient steps a rollout, an evaluation or a target network asks the same maze
        with the same weights again and again, and the rounds are most of the cost."""
        log_p = log_p.detach()
        last = self._last_settled  # (torch.equal is False for another shape too)
        if last is not None and torch.equal(last[0], log_p) and torch.equal(last[1], goal):
            return last[2]
        result = settle(log_p, goal, self.iterations)
        self._last_settled = (log_p.clone(), goal.clone(), result)
        return result

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        log_p, goal, which = self.maps(observations)
        agent = observations[:, 2:3]
        logs = self.log_values(log_p, goal, which, agent)
        # In units of the agent's own discount: the distance to the goal, and each neighbour's
        # step towards it (+1 closer, -1 farther; a wall clipped at -8). So `p` sets which
        # route is shortest, not how sure the policy is.
        unit = (-(log_p[which] * agent).sum((2, 3))).clamp_min(1e-3)
        distance = (-logs[:, :1] / unit).clamp_max(float(observations[0, 0].numel()))
        steps = ((logs[:, 1:] - logs[:, :1]) / unit).clamp(-8.0, 8.0)
        return torch.cat([distance, steps], dim=1)


class SplitHeads(nn.Module):
    """PPO's `mlp_extractor` over `ValuePropagation`'s features: the policy's layers read only
    the four step features, the value's only the distance (each through `net_arch`, as SB3's
    `MlpExtractor` builds them; `[]`: the linear heads read them directly).

    Why (envs/GENERALIZATION.md): with one shared input, a run whose distance feature sat at its
    clamp (121 on an 11x11 maze) while the propagation map was still young put weight on it in
    the policy head (0.109 x 121 = +13 on one action's logit): a one-hot softmax, whose gradient
    is about 0, and the run stalled at 0.03 held-out. The distance says nothing about which way
    to go, and the steps nothing about how far the goal is, so each head reads only its own.
    """

    def __init__(self, net_arch, activation_fn: type[nn.Module], device="auto"):
        super().__init__()
        actor = MlpExtractor(4, net_arch, activation_fn, device)
        critic = MlpExtractor(1, net_arch, activation_fn, device)
        self.policy_net, self.latent_dim_pi = actor.policy_net, actor.latent_dim_pi
        self.value_net, self.latent_dim_vf = critic.value_net, critic.latent_dim_vf

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return self.policy_net(features[:, 1:])

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self.value_net(features[:, :1])


class ValuePropagationPolicy(ActorCriticPolicy):
    """SB3's `ActorCriticPolicy` with `SplitHeads` (PPO with `image_net=vprop`)."""

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = SplitHeads(self.net_arch, self.activation_fn, self.device)
