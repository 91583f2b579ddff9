# exuCobot — the two commands: `make demo` (the main job) and `make test` (the tests).
# Each sets up what is missing first (tools/setup_env.py is idempotent).
PYTHON ?= python3
VENV   ?= .venv
VPY    := $(VENV)/bin/python

.PHONY: demo test setup lint bench clean

setup:
	@$(PYTHON) tools/setup_env.py --venv $(VENV)

demo: setup
	@$(VPY) tools/demo.py

# pytest exits 5 when it collected no tests: that is a failure here, not a pass.
# One worker: with two (pytest -n 2 --dist loadfile, which the suite supports), real-time
# sessions of both workers starve each other on 2 cores: 2 of 5 fresh clones and the run at a
# 1.2-core quota failed on load-broken contracts (CHANGELOG); they are being made load-proof.
test: setup lint
	@$(VPY) -m pytest --durations=20; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests" >&2; exit 1; fi; exit $$rc

lint: setup
	@$(VENV)/bin/ruff check .
	@$(VENV)/bin/mypy

bench: setup
	@$(VPY) benchmarks/run_all.py

clean:
	rm -rf build install log .pytest_cache
