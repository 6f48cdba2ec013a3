# heliotrope: the two set-up commands are `make demo` and `make test`.
# Everything is installed into .venv from pinned requirement files.

PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export CARGO_TERM_COLOR ?= never

.PHONY: demo test test-rust test-python test-wheel wheel docs bench develop clean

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
	$(PY) -m heliotrope compare --out out/demo --force

test-rust:
	cargo test --workspace --release --no-fail-fast

test-python: develop
	$(PY) -m pytest -q

# The abi3 wheel (one wheel for CPython >= 3.11), into dist/.
wheel: $(STAMP)
	rm -rf dist
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/maturin build --release --quiet --out dist

# The wheel installed into a fresh virtualenv, run from outside the checkout (tests/test_wheel.py).
test-wheel: wheel
	HELIOTROPE_WHEEL=$$(ls dist/heliotrope-*.whl) $(PY) -m pytest -q -s tests/test_wheel.py

test: develop test-rust test-python test-wheel

bench: develop
	cargo bench --workspace --bench '*' -- --noplot 2>&1 | grep -v -E '^(Benchmarking|Found|  [0-9]+ \(|Gnuplot|\s*$$)' | grep -B1 'time:'
	$(PY) -m heliotrope bench
	rm -rf out/mc-bench && $(PY) -m heliotrope mc examples/scenarios/monte_carlo.toml --runs 200 --hours 1 --out out/mc-bench --no-report | grep -i throughput

# The documentation site (docs/ and the API reference from the docstrings) into site/, offline;
# any warning fails the build.
DOCS_STAMP := $(VENV)/.docs-installed
$(DOCS_STAMP): $(STAMP) requirements/docs.txt
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements/docs.txt
	touch $(DOCS_STAMP)

docs: develop $(DOCS_STAMP)
	$(VENV)/bin/mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) target out dist site
