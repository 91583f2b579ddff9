"""Settings for every test of the workspace.

Property-based tests run a fixed set of examples: Hypothesis draws new examples on every run
unless told otherwise, so a CI run could fail on an example no earlier run tried (it did once,
in test_mock_panda). `derandomize` makes the examples a function of the test alone (with
Hypothesis' constants from imported local modules switched off, below).
Explore with new examples: `HYPOTHESIS_PROFILE=explore make test`.

Tests can run on two pytest-xdist workers (`pytest -n 2 --dist loadgroup`: a file's
module-scoped sessions stay on one worker, the real-process sessions run one at a time); each
worker takes DDS domains of its own. `make test` runs the tests without ROS 2 processes on
two, then the `dds` tests on two (Makefile).

Every process runs on the project's Fast DDS transport, UDPv4 on loopback (no shared memory).
Stale Fast DDS shared-memory segments of earlier runs, or of a process that chose its own
profile, are still removed before the session: every process the tests
SIGKILL (on purpose: the recorder's crash test, a simulation dying under vr_sync) leaves its
`/dev/shm/fastrtps_*` files behind, and with a few hundred of them from earlier runs on this
machine the next runs' DDS traffic stalled often enough to fail the haptic-loop underrun check
(2 of 3 runs; 0 of 2 after removing them). Fast DDS's own cleaner does it (`fastdds shm
clean`): only what no live participant holds is removed.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from hypothesis import settings

# no deadline: a per-example wall-clock limit (hypothesis' default 200 ms) is a timing verdict
# on a shared machine — a property test failed on it (402 ms) with the other worker busy
settings.register_profile("ci", derandomize=True, database=None, print_blob=True,
                          deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def _examples_independent_of_imported_modules() -> None:
    """Hypothesis (6.13x on) also draws constants it collects from every local module imported
    at the time (`providers._get_local_constants`): which modules a pytest-xdist worker has
    imported depends on which tests it ran before, so a derandomized test drew other examples
    in other runs (test_lag_recovery's random stalls failed in one distribution of the tests
    and passed alone). Collect none: the examples are a function of the test alone again.
    Hypothesis is pinned; if its internals move this fails loudly instead of going quiet."""
    from hypothesis.internal.conjecture import providers
    if not callable(getattr(providers, "_get_local_constants", None)) or \
            not hasattr(providers, "Constants"):
        raise RuntimeError("conftest: hypothesis.internal.conjecture.providers no longer has "
                           "_get_local_constants/Constants; re-check how its examples depend "
                           "on imported modules")
    empty = providers.Constants()
    providers._get_local_constants = lambda: empty


if os.environ.get("HYPOTHESIS_PROFILE", "ci") == "ci":
    _examples_independent_of_imported_modules()


def _domain_slot() -> None:
    """Give each pytest-xdist worker its own share of the DDS domains (harness/dds_domain.py):
    workers start nodes at the same time, and two sessions in one domain would match."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    if worker is not None:
        os.environ["EXUCOBOT_DOMAIN_SLOT"] = (
            f"{int(worker.removeprefix('gw'))}/{os.environ['PYTEST_XDIST_WORKER_COUNT']}")


_domain_slot()


def _transport() -> None:
    """Every test process, and every process it starts, on the project's transport (UDPv4 on
    loopback, nodes/dds_transport.py): the observers must speak to the nodes the way the nodes
    speak to each other."""
    from exucobot_bridge.nodes.dds_transport import use_project_transport
    use_project_transport()


_transport()


def pytest_sessionstart(session: object) -> None:
    if os.environ.get("PYTEST_XDIST_WORKER"):  # the controller cleans before workers start
        return
    # what SIGKILLed test processes on Fast DDS's shared memory left in /dev/shm, with Fast
    # DDS's own cleaner (it keeps what a live participant holds; test/test_shm_cleanup.py)
    fastdds = Path(sys.prefix) / "bin" / "fastdds"
    if fastdds.is_file() and Path("/dev/shm").is_dir():
        cleaned = subprocess.run([str(fastdds), "shm", "clean"], capture_output=True,
                                 text=True, timeout=120)
        zombies = re.findall(r"(\d+) zombie (?:ports|segments) cleaned", cleaned.stdout)
        if cleaned.returncode != 0:
            print(f"fastdds shm clean failed ({cleaned.returncode}): {cleaned.stderr.strip()}")
        elif any(int(n) for n in zombies):
            print("fastdds shm clean: " + cleaned.stdout.strip().replace("\n", "; "))


REAL_PROCESSES_GROUP = "real_processes"


def pytest_collection_modifyitems(config: object, items: list) -> None:
    """Work units of `pytest -n 2 --dist loadgroup`: every `dds` test that runs a session (the
    1 kHz loop, a simulation, a renderer, franky-sim, for seconds) is in one group, so it runs
    on one worker, one after another: two sessions never compete with each other for the 2
    cores. Every other file is a unit of its own (its module fixtures run once), and so is each
    file of `dds` tests marked `beside_sessions` (processes that start, are judged by their
    exit code, log or a round trip, and end): they run on the other worker, beside the
    sessions. `make test` runs the tests without `dds` on two workers, then the `dds` ones on
    two with this grouping (Makefile)."""
    import pytest
    for item in items:
        one_at_a_time = (item.get_closest_marker("dds") is not None
                         and item.get_closest_marker("beside_sessions") is None)
        group = REAL_PROCESSES_GROUP if one_at_a_time else item.nodeid.split("::", 1)[0]
        item.add_marker(pytest.mark.xdist_group(group))
