"""A fingerprint of the swing's numbers, to check that a change leaves them bit for bit: the
SHA-256 of every observation, reward and energy of random-action episodes (3 modes x Box and
phase observations x default and ball-bearing damping, 60 s each, action seed 1, reset seed 3),
and the reference controllers' amplitude and return over 120 s (seed 0).

    python -m benchmarks.swing_fingerprint        # about 10 s; run it on two commits, compare

Issue 35 (envs/ROBOT.md): with every robot option off, this commit and d24e9df (before the
robot model) print the same lines.
"""

from __future__ import annotations

import hashlib

import numpy as np

from envs.swing import MODES, ReferenceController, SwingEnv, rollout


def main() -> int:
    digest = hashlib.sha256()
    for mode in MODES:
        for observation in ("box", "phase"):
            for damping in (True, "low"):
                env = SwingEnv(mode=mode, observation=observation, damping=damping,
                               episode_seconds=60)  # fmt: skip
                rng = np.random.default_rng(1)
                env.reset(seed=3)
                done = False
                while not done:
                    obs, reward, over, truncated, info = env.step(
                        int(rng.integers(env.action_space.n))
                    )
                    digest.update(np.asarray(obs).tobytes())
                    digest.update(np.float64(reward).tobytes())
                    digest.update(np.float64(info["energy"]).tobytes())
                    done = over or truncated
        result = rollout(ReferenceController(mode), mode, seed=0, episode_seconds=120)
        print(mode, repr(result["amplitude_deg"]), repr(result["episode_return"]))
    print(digest.hexdigest())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
