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

# Two phases. First every test that starts no ROS 2 processes (simulated-time harness, cores,
# lockstep franky-sim, Xvfb): deterministic or load-proof, on UNIT_WORKERS pytest-xdist
# workers. Then the `dds` tests (real nodes over Fast DDS) on DDS_WORKERS: the sessions (the
# 1 kHz loop, a simulation, franky-sim, for seconds) one at a time on one worker, the tests
# marked `beside_sessions` (refusals, signals, round trips) beside them (conftest.py's
# groups); not beside CPU-bound tests: there, contracts of theirs broke on 2 cores (CHANGELOG,
# "Measured, not adopted"). pytest exits 5 when it collected no tests: a failure.
UNIT_WORKERS ?= 2
DDS_WORKERS ?= 2
test: setup lint
	@$(VPY) -m pytest -m "not dds" -n $(UNIT_WORKERS) --dist loadgroup --durations=10; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests (not dds)" >&2; exit 1; fi; \
	$(VPY) -m pytest -m dds -n $(DDS_WORKERS) --dist loadgroup --durations=10; rc2=$$?; \
	if [ $$rc2 -eq 5 ]; then echo "make test: pytest collected no dds tests" >&2; exit 1; fi; \
	[ $$rc -eq 0 ] && [ $$rc2 -eq 0 ]

lint: setup
	@$(VENV)/bin/ruff check .
	@$(VENV)/bin/mypy

bench: setup
	@$(VPY) benchmarks/run_all.py

clean:
	rm -rf build install log .pytest_cache
