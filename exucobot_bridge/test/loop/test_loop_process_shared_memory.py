"""LoopProcess leaves no shared-memory segment behind when it closes, even while someone still
holds its channels or a view of its buffer (the close used to swallow that BufferError and skip
the unlink)."""

from __future__ import annotations

from pathlib import Path

import pytest

from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels, regions
from exucobot_bridge.loop.loop_process import LoopProcess

SHM = Path("/dev/shm")


def test_a_closed_loop_process_leaves_no_segment(recwarn):
    loop = LoopProcess(LoopConfig())
    segment = SHM / loop.shm_name
    assert segment.exists()
    assert loop.close() in (True, False)
    assert not segment.exists()
    assert not [w for w in recwarn if "shared memory" in str(w.message)]


def test_channels_kept_by_a_caller_are_released_and_the_segment_unlinked(recwarn):
    loop = LoopProcess(LoopConfig())
    segment = SHM / loop.shm_name
    kept = loop.channels  # its memoryviews used to keep the mapping and make close() fail
    loop.close()
    assert not segment.exists()
    assert not [w for w in recwarn if "shared memory" in str(w.message)]
    with pytest.raises(AttributeError):
        kept.state  # noqa: B018 — released, not a view of unmapped memory


def test_a_buffer_view_held_elsewhere_is_named_and_the_segment_still_unlinked():
    loop = LoopProcess(LoopConfig())
    segment = SHM / loop.shm_name
    held = loop._shm.buf[:64]  # a view of the buffer the channels do not own
    with pytest.warns(RuntimeWarning, match=rf"shared memory {loop.shm_name} unlinked but "
                                            "still mapped"):
        loop.close()
    assert not segment.exists()
    held.release()


def test_released_channels_let_go_of_their_buffer():
    buffer = bytearray(regions().total)
    channels = LoopChannels(memoryview(buffer))
    with pytest.raises(BufferError):
        buffer.extend(b"\0")  # a bytearray cannot resize while a view of it exists
    channels.release()
    buffer.extend(b"\0")
    assert len(buffer) == regions().total + 1
