from __future__ import annotations

import os
import subprocess
import sys
import time
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np
import pytest

import exucobot_bridge
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.sample_ring import RECORD_WORDS, SampleRing

N_SAMPLES = 2000


def _sample(i: int) -> ReferenceSample:
    f = float(i)
    return ReferenceSample(
        i,
        f * 0.01,
        0.01,
        1_700_000_000_000_000_000 + i,
        (f, f + 0.1, f + 0.2),
        (-f, 1.0, 2.0),
        (3.0, f, 4.0),
        (5.0, 6.0, f),
    )


def test_pushed_samples_pop_back_identical_in_order():
    ring = SampleRing(bytearray(SampleRing.nbytes(4)), 4)
    for i in range(3):
        assert ring.push(_sample(i))
    assert len(ring) == 3
    assert [ring.pop() for _ in range(3)] == [_sample(i) for i in range(3)]
    assert ring.pop() is None


def test_a_full_ring_refuses_the_push_and_counts_it():
    ring = SampleRing(bytearray(SampleRing.nbytes(2)), 2)
    assert ring.push(_sample(0)) and ring.push(_sample(1))
    assert not ring.push(_sample(2))
    assert ring.dropped_full == 1
    assert ring.pop() == _sample(0)


def test_pop_into_copies_into_the_callers_record_keeping_int64_fields_exact():
    ring = SampleRing(bytearray(SampleRing.nbytes(3)), 3)
    out = np.zeros(RECORD_WORDS)
    assert not ring.pop_into(out)
    for i in range(7):  # wraps around the ring twice
        ring.push(_sample(i))
        assert ring.pop_into(out)
        ints = out.view(np.int64)
        assert ints[0] == i and ints[3] == 1_700_000_000_000_000_000 + i
        assert out[4] == float(i)


def test_a_too_small_buffer_is_a_config_error():
    with pytest.raises(ConfigError, match="capacity 4 needs"):
        SampleRing(bytearray(10), 4)
    with pytest.raises(ConfigError, match="capacity must be >= 1"):
        SampleRing(bytearray(1000), 0)


_PRODUCER = """
import sys, time
from multiprocessing import resource_tracker, shared_memory
from pathlib import Path
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.sample_ring import SampleRing
name, capacity, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
shm = shared_memory.SharedMemory(name=name)
# Python < 3.13 registers attached segments with this process's resource tracker, which would
# unlink the creator's segment when this process exits; the creator owns it.
resource_tracker.unregister(shm._name, "shared_memory")
ring = SampleRing(shm.buf, capacity)
i = 0
while i < n:
    f = float(i)
    sample = ReferenceSample(i, f * 0.01, 0.01, 1_700_000_000_000_000_000 + i,
                             (f, f + 0.1, f + 0.2), (-f, 1.0, 2.0), (3.0, f, 4.0), (5.0, 6.0, f))
    if ring.push(sample):
        i += 1
    else:
        time.sleep(0)
del ring
shm.close()
"""


def test_samples_cross_a_real_process_boundary_complete_and_in_order():
    capacity = 8  # small, so the producer keeps hitting a full ring
    shm = shared_memory.SharedMemory(create=True, size=SampleRing.nbytes(capacity))
    package_root = str(Path(exucobot_bridge.__file__).resolve().parents[1])
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([package_root, os.environ.get("PYTHONPATH", "")]),
    }
    try:
        ring = SampleRing(shm.buf, capacity)
        producer = subprocess.Popen(
            [sys.executable, "-c", _PRODUCER, shm.name, str(capacity), str(N_SAMPLES)], env=env
        )
        received: list[ReferenceSample] = []
        deadline = time.monotonic() + 30.0
        while (
            len(received) < N_SAMPLES
            and time.monotonic() < deadline
            and (producer.poll() is None or len(ring))
        ):
            sample = ring.pop()
            if sample is None:
                time.sleep(0)
            else:
                received.append(sample)
        assert producer.wait(10.0) == 0
        assert received == [_sample(i) for i in range(N_SAMPLES)]
        del ring
    finally:
        shm.close()
        shm.unlink()
