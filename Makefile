# The project's habits, one target each. `make train` and `make test` set up .venv when missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PY     := $(BIN)/python
STAMP  := $(VENV)/.installed
ALGO   ?= q
ENV    ?= maze:random-10x10
SEED   ?= 0

.PHONY: help setup train test lint format bench bench-quick mazes docs clean

help:
	@echo "make train   train ALGO=$(ALGO) on ENV=$(ENV) (SEED=$(SEED)), print the evaluation"
	@echo "make test    lint + the test suite"
	@echo "make lint    ruff check"
	@echo "make format  ruff format + import sort"
	@echo "make bench   rerun every benchmark and regenerate benchmarks/RESULTS.md (~100 min)"
	@echo "make bench-quick  every benchmark on a tiny budget (a smoke test, part of make test)"
	@echo "make mazes   regenerate the bundled mazes from their recipes"
	@echo "make docs    redraw the pictures in docs/"
	@echo "make clean   remove checkpoints/ runs (keeps .venv and checkpoints/pretrained)"

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

train: $(STAMP)
	$(PY) train.py --algo $(ALGO) --env $(ENV) --seed $(SEED) --progress
	@echo "TensorBoard: $(BIN)/tensorboard --logdir checkpoints"

# Two pytest workers (pytest-xdist), each taking the next test as it finishes one: the suite
# waits on subprocesses, Ray and file writes as much as it computes (467 s -> 271 s on 2 cores).
test: $(STAMP) lint
	$(PY) -m pytest -n 2 --dist worksteal

lint: $(STAMP)
	$(BIN)/ruff check .

format: $(STAMP)
	$(BIN)/ruff check --select I --fix .
	$(BIN)/ruff format .

# Each benchmark writes benchmarks/results/<name>.md + .json; report.py gathers them into
# benchmarks/RESULTS.md. Their runs are Ray tasks (benchmarks/engine.py: a local Ray, or the
# cluster of RAY_ADDRESS). bench-quick does the same on tiny budgets with plain processes
# (RESULTS-quick.md, ignored).
# The names live in benchmarks/registry.py (standard library only: read before .venv exists).
BENCHMARKS := $(shell $(PYTHON) -m benchmarks.registry)

bench: $(STAMP)
	@test -n "$(BENCHMARKS)" || { echo "error: no benchmark names from benchmarks/registry.py"; exit 2; }
	@for b in $(BENCHMARKS); do echo "== python -m benchmarks.$$b"; $(PY) -m benchmarks.$$b || exit 1; done
	$(PY) -m benchmarks.report

# Two at a time: a smoke test, not a measurement (the speed ratios of a quick run mean little).
bench-quick: $(STAMP)
	@test -n "$(BENCHMARKS)" || { echo "error: no benchmark names from benchmarks/registry.py"; exit 2; }
	@$(MAKE) --no-print-directory -j2 $(BENCHMARKS:%=quick-%)
	$(PY) -m benchmarks.report --quick

quick-%: $(STAMP)
	@echo "== python -m benchmarks.$* --quick"
	@log=benchmarks/results/$*-quick.log; \
		$(PY) -m benchmarks.$* --quick > $$log 2>&1 || { tail -30 $$log; exit 1; }

quick-stats: quick-holdout  # its statistics are of the holdout runs

mazes: $(STAMP)
	$(PY) -m envs.generators

docs: $(STAMP)
	$(PY) evaluate.py --optimum --env maze:perfect-21x21 --render docs/perfect-21x21.png > /dev/null
	$(PY) evaluate.py --optimum --env compound --render docs/compound.png > /dev/null
	$(PY) evaluate.py --optimum --env maze:perfect-21x21 --gif docs/perfect-21x21.gif > /dev/null

clean:
	find checkpoints -mindepth 1 -maxdepth 1 ! -name .gitkeep ! -name pretrained -exec rm -rf {} +
