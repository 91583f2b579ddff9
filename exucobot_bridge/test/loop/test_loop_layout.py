"""The loop's shared-memory records, one NumPy structured dtype each (the state and command
slots, the reference-sample, user-wrench and tick-history rings): word indices derived from the
dtype on the 1 kHz path, names elsewhere; both must agree on every field."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop import user_wrench_playout
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda
from exucobot_bridge.trajectory import sample_ring


@pytest.mark.parametrize(("dtype", "words"), [
    (L.STATE_DTYPE, L.STATE_WORDS), (L.COMMAND_DTYPE, L.COMMAND_WORDS),
    (sample_ring.RECORD_DTYPE, sample_ring.RECORD_WORDS),
    (user_wrench_playout.RECORD_DTYPE, user_wrench_playout.RECORD_WORDS),
    (L.TICK_DTYPE, L.TICK_WORDS)],
    ids=["state", "command", "reference sample", "user wrench", "tick"])
def test_the_fields_tile_the_words_one_after_another(dtype: np.dtype, words: int) -> None:
    offset = 0
    for name in dtype.names or ():
        field, at = dtype.fields[name][:2]
        assert at == offset, f"{name} at byte {at}, expected {offset}"
        assert field.base.itemsize == 8 and field.base.kind in "if", name
        offset += field.itemsize
    assert offset == dtype.itemsize == 8 * words


def test_what_the_loop_writes_by_word_the_node_reads_by_name() -> None:
    config = LoopConfig(backend="mock", realtime=False)
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    for _ in range(25):
        loop.tick()
    words = np.zeros(L.STATE_WORDS)
    channels.state.read_into(words)
    fields = L.state_fields(words)
    state = loop.state
    assert int(fields["tick"]) == 25
    assert int(fields["robot_time_ns"]) == state.time_ns
    np.testing.assert_array_equal(fields["q_rad"], state.q_rad)
    np.testing.assert_array_equal(fields["dq_rad_s"], state.dq_rad_s)
    np.testing.assert_array_equal(fields["position_base_m"], state.position_base_m)
    np.testing.assert_array_equal(fields["orientation_base_xyzw"], state.orientation_base_xyzw)
    np.testing.assert_array_equal(fields["wrench_base"], loop.published_wrench_base)
    assert L.STATE_NAMES[int(fields["streamer_state"])] == loop.streamer.state.name
    assert L.ROBOT_MODES[int(fields["mode"])] == state.robot_mode
    assert int(fields["target_fill"]) == config.streamer.target_fill
    assert float(fields["success_rate"]) == state.control_command_success_rate
    for name in L.STATE_DTYPE.names or ():
        kind = L.STATE_DTYPE.fields[name][0].base.kind
        assert (L.STATE_DTYPE.fields[name][1] // 8 in L.INT_WORDS) == (kind == "i"), name


def test_a_tick_record_is_the_leading_words_of_the_state_record_by_the_same_names() -> None:
    assert L.TICK_DTYPE.names == L.TICK_FIELDS == L.STATE_DTYPE.names[:len(L.TICK_FIELDS)]
    for name in L.TICK_FIELDS:
        assert L.TICK_DTYPE.fields[name] == L.STATE_DTYPE.fields[name], name


def test_the_loop_keeps_every_tick_as_the_state_slot_showed_it() -> None:
    config = LoopConfig(backend="mock", realtime=False)
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    words = np.zeros(L.STATE_WORDS)
    channels.tick_history.drain()  # the state written at construction (tick 0)
    shown = []
    for _ in range(30):
        loop.tick()
        channels.state.read_into(words)
        shown.append(words[:L.TICK_WORDS].copy())
    kept = channels.tick_history.drain()
    np.testing.assert_array_equal(kept, np.array(shown))  # bit for bit, ints included
    assert [int(L.tick_fields(row)["tick"]) for row in kept] == list(range(1, 31))
    assert len(channels.tick_history) == 0


def test_a_record_of_another_size_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match=r"a state record is 69 float64 words"):
        L.state_fields(np.zeros(L.STATE_WORDS - 1))
    with pytest.raises(ValueError, match=r"a tick record is 36 float64 words"):
        L.tick_fields(np.zeros(L.TICK_WORDS + 1))
