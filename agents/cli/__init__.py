"""The command lines: `train.py`, `evaluate.py` and `sweep.py` at the top of the project are
entry points only; each one's parser and logic is the module of the same name here (`main(argv)`
is what tests and benchmarks call). `common.py` is what they share: one-line errors (exit 2),
Ctrl-C and SIGTERM as a clean stop, `--hp` parsing, the metrics' printout.
"""
