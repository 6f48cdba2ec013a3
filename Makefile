# heliotrope: the two set-up commands are `make demo` and `make test`.
# Everything is installed into .venv from pinned requirement files.

PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export CARGO_TERM_COLOR ?= never

.PHONY: demo test test-rust test-python test-wheel wheel docs bench bench-long bench-baseline bench-peers fuzz develop clean

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(PY) requirements/build.txt requirements/runtime.txt requirements/test.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements/build.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements/runtime.txt -r requirements/test.txt
	touch $(STAMP)

# Builds the extension in release mode into .venv, profile-guided where llvm-profdata is at hand
# (tools/build_extension.sh; PGO=0 for the plain build). Re-run on every call; cargo is incremental.
PGO ?= 1
export PGO
develop: $(STAMP)
	tools/build_extension.sh develop

demo: develop
	$(PY) -m heliotrope compare --out out/demo --force

test-rust:
	cargo test --workspace --release --no-fail-fast

test-python: develop
	$(PY) -m pytest -q

# The abi3 wheel (one wheel for CPython >= 3.11), into dist/.
wheel: develop
	tools/build_extension.sh wheel

# The wheel installed into a fresh virtualenv, run from outside the checkout (tests/test_wheel.py).
test-wheel: wheel
	HELIOTROPE_WHEEL=$$(ls dist/heliotrope-*.whl) $(PY) -m pytest -q -s tests/test_wheel.py

test: develop test-rust test-python test-wheel

# Criterion micro-benchmarks, then the whole-run figures (python/heliotrope/bench.py); with the
# baseline built (make bench-baseline), its mission loop against this one's too, and with Basilisk
# installed (make bench-peers), the Basilisk ratio. The table lists every figure of issue 13, with
# the command for those not measured (the 30-day run: make bench-long).
bench: develop
	cargo bench --workspace --bench '*' -- --noplot 2>&1 | grep -v -E '^(Benchmarking|Found|  [0-9]+ \(|Gnuplot|\s*$$)' | grep -B1 'time:'
	$(PY) -m heliotrope bench $(if $(wildcard $(BASELINE)/site/.built),--baseline $(BASELINE)/site) \
		$(if $(wildcard $(PEERS_STAMP)),--with peers)

# A 30-day run: does it complete, and its peak memory against a 24 h run's (minutes).
bench-long: develop
	$(PY) -m heliotrope bench --only long

# The mission loop of commit $(BASELINE_COMMIT), built once from `git archive` into $(BASELINE)
# (its own cargo target folder: the first build takes as long as a clean one), against this build's.
BASELINE_COMMIT ?= 5bad8bf
BASELINE := out/bench-baseline/$(BASELINE_COMMIT)
$(BASELINE)/site/.built: | $(STAMP)
	rm -rf $(BASELINE) && mkdir -p $(BASELINE)/src
	git archive $(BASELINE_COMMIT) | tar -x -C $(BASELINE)/src
	cd $(BASELINE)/src && CARGO_TARGET_DIR=$(abspath $(BASELINE))/target $(abspath $(VENV))/bin/maturin build \
		--release --quiet --interpreter $(abspath $(PY)) --out $(abspath $(BASELINE))/wheel
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --target $(BASELINE)/site $(BASELINE)/wheel/*.whl
	touch $@

bench-baseline: develop $(BASELINE)/site/.built
	$(PY) -m heliotrope bench --only loop --baseline $(BASELINE)/site

# heliotrope against Basilisk (bench/README.md); Basilisk lives in its own virtualenv.
PEERS_VENV := .venv-peers
PEERS_STAMP := $(PEERS_VENV)/.installed
$(PEERS_STAMP): requirements/peers.txt
	$(PYTHON) -m venv $(PEERS_VENV)
	$(PEERS_VENV)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements/peers.txt
	touch $@

bench-peers: develop $(PEERS_STAMP)
	$(PY) bench/peers.py

# The documentation site (docs/ and the API reference from the docstrings) into site/, offline;
# any warning fails the build.
DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP) requirements/docs.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements/docs.txt
	touch $(DOCS_STAMP)

docs: develop $(DOCS_STAMP)
	$(VENV)/bin/mkdocs build --strict --site-dir site

# Mutation fuzzing of the loaders and the mission run (tests/fuzzing.py): prints
# the outcome counts by category; fails on any panic, crash, hang, traceback
# or success with non-finite metrics. Not part of `make test` (a few hundred
# mutants of it run there).
FUZZ_MUTANTS ?= 5000
FUZZ_SEED ?= 0
fuzz: develop
	$(PY) -m tests.fuzzing --mutants $(FUZZ_MUTANTS) --seed $(FUZZ_SEED)

clean:
	rm -rf $(VENV) $(PEERS_VENV) target out dist site
