# Two set-up commands: `make demo` and `make test` (see README.md).
PY      ?= python3
VENV    ?= .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: demo test test-fast lint format bench bench-large install clean clean-cache reproduce reproduce-around reproduce-quick sweep ci-report

# Two installs: the demo's (dualmotor and what it imports) and the developers' (plus pytest, hypothesis, ruff,
# Dask: the dev extra). pip is not quiet: the first install downloads for minutes, and its lines show progress.
DEMO_STAMP := $(VENV)/.installed-demo

$(VENV)/bin/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip

$(DEMO_STAMP): pyproject.toml | $(VENV)/bin/python
	@echo "installing dualmotor and its runtime dependencies into $(VENV) (a few minutes the first time) ..."
	$(BIN)/pip install --progress-bar on -e .
	touch $(DEMO_STAMP)

$(STAMP): pyproject.toml | $(VENV)/bin/python
	@echo "installing dualmotor with the developer tools (pytest, hypothesis, ruff, Dask) into $(VENV) ..."
	$(BIN)/pip install --progress-bar on -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# The demo uses the developers' install where there is one (it has everything the demo needs), else its own.
demo: $(if $(wildcard $(STAMP)),$(STAMP),$(DEMO_STAMP))
	$(BIN)/dualmotor run step
	@echo ""
	@echo "dualmotor is installed in the virtual environment $(abspath $(VENV))."
	@echo "To use it from this shell, activate it first:"
	@echo ""
	@echo "    source $(VENV)/bin/activate"
	@echo ""
	@echo "then, for example: dualmotor run weight --lambda s   (README.md, \"A first comparison\")"

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/pytest -q -n auto

# The quick loop while editing: every test except those marked slow (whole runs, CLI round trips, sweeps,
# figures, subprocesses), on one pytest-xdist worker per core (docs/development.md has its times).
# `make test` runs everything, the same way.
test-fast: $(STAMP)
	$(BIN)/pytest -q -n auto -m "not slow"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

# Every figure of results/bench.json in one call (docs/sweeps.md: what each one measures): the core, the batch,
# the sweeps, the thesis suite and the parent's memory over a 10,000-run sweep (about 3 minutes when idle).
# BENCH_ARGS='--large 0' skips the 10,000-run sweep; make bench-large measures only it.
BENCH_ARGS ?=
bench: $(STAMP)
	$(BIN)/python -m dualmotor_cli.studies.bench --large 10000 $(BENCH_ARGS)

bench-large: $(STAMP)
	$(BIN)/python -m dualmotor_cli.studies.bench --only-large --large 10000 $(BENCH_ARGS)

# Sweeps (docs/sweeps.md). JOBS=N limits the worker processes (default: all cores); SWEEP_ARGS passes more options.
JOBS       ?=
SWEEP_ARGS ?=
JOBS_OPT   := $(if $(JOBS),--jobs $(JOBS))

# The thesis suite (chapter 6) over an ensemble of 64 racks drawn from experiments/uncertainty.yaml, with its
# report, into results/reproduce/: run directories, summary.csv (a member column and the drawn values),
# ensemble.csv, report.md/.html and the figures (docs/sweeps.md, Ensembles). Starts from scratch; RESUME=1
# continues one that was killed; SEED=N draws another ensemble.
# reproduce-quick: today's single-run suite (experiments/sweeps/thesis.yaml, 78 runs) into results/reproduce-quick/.
REPRODUCE_OUT       ?= results/reproduce
REPRODUCE_QUICK_OUT ?= results/reproduce-quick
SEED                ?=
reproduce: $(STAMP)
	$(if $(RESUME),,rm -rf $(REPRODUCE_OUT))
	$(BIN)/dualmotor sweep experiments/sweeps/thesis-ensemble.yaml --out $(REPRODUCE_OUT) --report \
		$(if $(RESUME),--resume) $(if $(SEED),--seed $(SEED)) $(JOBS_OPT) $(SWEEP_ARGS)

# reproduce-around: the same suite over 64 racks drawn around the default (calibrated) rack, ±10 % of each range
# (experiments/sweeps/thesis-ensemble-around-default.yaml), into results/reproduce-around/.
REPRODUCE_AROUND_OUT ?= results/reproduce-around
reproduce-around: $(STAMP)
	$(if $(RESUME),,rm -rf $(REPRODUCE_AROUND_OUT))
	$(BIN)/dualmotor sweep experiments/sweeps/thesis-ensemble-around-default.yaml --out $(REPRODUCE_AROUND_OUT) \
		--report $(if $(RESUME),--resume) $(if $(SEED),--seed $(SEED)) $(JOBS_OPT) $(SWEEP_ARGS)

reproduce-quick: $(STAMP)
	$(if $(RESUME),,rm -rf $(REPRODUCE_QUICK_OUT))
	$(BIN)/dualmotor sweep experiments/sweeps/thesis.yaml --out $(REPRODUCE_QUICK_OUT) $(if $(RESUME),--resume) \
		$(JOBS_OPT) $(SWEEP_ARGS)

# Any sweep file: make sweep SWEEP=experiments/sweeps/example.yaml [SWEEP_ARGS='--resume'] -> results/sweeps/<name>/
sweep: $(STAMP)
	@test -n "$(SWEEP)" || { echo "usage: make sweep SWEEP=experiments/sweeps/<name>.yaml [JOBS=N] [SWEEP_ARGS='--resume']" >&2; exit 2; }
	$(BIN)/dualmotor sweep $(SWEEP) $(JOBS_OPT) $(SWEEP_ARGS)

# CI's reduced suite and its report into results/ci-report/ (.ci/run); fails if a run fails or diverges or the
# report cannot be built.
CI_REPORT_OUT ?= results/ci-report
ci-report: $(STAMP)
	rm -rf $(CI_REPORT_OUT)
	$(BIN)/dualmotor sweep experiments/sweeps/ci.yaml --out $(CI_REPORT_OUT) --report --quiet $(JOBS_OPT) $(SWEEP_ARGS)

# numba caches compiled code beside the sources; a cached function does not notice edits to helpers it
# inlined from another file, so developers editing the core clear the cache with this.
clean-cache:
	find dualmotor_cli -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) build *.egg-info
