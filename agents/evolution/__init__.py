"""Evolutionary neural networks (`--algo es`).

`es.py` is the learner (a genetic algorithm over small MLP policies); `genome.py` the network a
genome encodes, its torch twin for export and the `genome.npz` file. EVOLUTION.md has the notes.
"""
