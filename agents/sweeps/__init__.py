"""Hyperparameter sweeps (`sweep.py`).

`sweep.py` runs the trials (Optuna proposes, Ray Tune runs and prunes); `search_space.py` reads
what a sweep varies (`hyperparams/spaces/<algo>.yml`); `sweep_report.py` writes what a sweep
leaves beside its trials (`best.yml`, `summary.md`, plots).
"""
