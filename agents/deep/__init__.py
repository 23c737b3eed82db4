"""Deep learners: Stable-Baselines3 DQN and PPO behind the common learner protocol.

`sb3.py` is the adapter (`dqn`, `ppo`); `sb3_args.py` their settings and ranges;
`sb3_resume.py` what a checkpoint keeps for a bit-identical resume (`sb3_replay.py`: the
DummyVecEnv copies' episodes in progress, replayed on resume); `networks.py` and
`value_propagation.py` the feature extractors plugged into SB3's policies; `finite_vec_env.py`
the vectorized env that steps many copies of a finite world at once. DQN.md has the notes.
"""
