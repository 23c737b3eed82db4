"""Runs: what `train.py` and `evaluate.py` do, as library calls.

`run_config.py` is what a run is (`RunConfig`, `resolve_config`) and the one reader of a run's
`config.yml` (`read_config`); `presets.py` the `hyperparams/<algo>.yml` entries a world gets;
`training.py` one training job (`run_training`) and a run loaded back (`load_run`);
`resume.py` what `--resume` does to a run's logs; `compare.py` runs grouped over seeds
(`evaluate.py --compare`); `play_maze.py` a run played on another maze (`evaluate.py --env`).
"""
