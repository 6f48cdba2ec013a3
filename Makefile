# heliotrope: the two set-up commands are `make demo` and `make test`.
# Everything is installed into .venv from pinned requirement files.

PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export CARGO_TERM_COLOR ?= never

.PHONY: demo test test-rust test-python bench fuzz develop clean

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(PY) requirements/build.txt requirements/runtime.txt requirements/test.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements/build.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements/runtime.txt -r requirements/test.txt
	touch $(STAMP)

# Builds the extension in release mode into .venv (re-run on every call; cargo is incremental).
develop: $(STAMP)
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin develop --release --quiet

demo: develop
	$(PY) -m heliotrope compare --out out/demo

test-rust:
	cargo test --workspace --release --no-fail-fast

test-python: develop
	$(PY) -m pytest -q

test: develop test-rust test-python

bench: develop
	cargo bench --workspace --bench '*' -- --noplot 2>&1 | grep -v -E '^(Benchmarking|Found|  [0-9]+ \(|Gnuplot|\s*$$)' | grep -B1 'time:'
	$(PY) -m heliotrope bench
	rm -rf out/mc-bench && $(PY) -m heliotrope mc examples/scenarios/monte_carlo.toml --runs 200 --hours 1 --out out/mc-bench --no-report | grep -i throughput

# Mutation fuzzing of the loaders and the mission run (tests/fuzzing.py): prints
# the outcome counts by category; fails on any panic, crash, hang, traceback
# or success with non-finite metrics. Not part of `make test` (a few hundred
# mutants of it run there).
FUZZ_MUTANTS ?= 5000
FUZZ_SEED ?= 0
fuzz: develop
	$(PY) -m tests.fuzzing --mutants $(FUZZ_MUTANTS) --seed $(FUZZ_SEED)

clean:
	rm -rf $(VENV) target out
