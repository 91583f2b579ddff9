from __future__ import annotations

import math

import pytest

from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.validation import RejectReason, SampleValidator, Workspace

WORKSPACE = Workspace((-0.9, -0.9, 0.0), (0.9, 0.9, 1.3), (0.0, 0.0, 0.333), 0.855)
START = (0.4, 0.0, 0.4)


def _validator() -> SampleValidator:
    return SampleValidator(PANDA, WORKSPACE, 0.25, START)


def _s(seq=1, p=START, v=(0.0, 0.0, 0.0), a=(0.0, 0.0, 0.0), duration=0.01, t=None):
    return ReferenceSample(seq, seq * 0.01 if t is None else t, duration, 0, p, v, a)


@pytest.mark.parametrize(
    ("sample", "reason"),
    [
        (_s(p=(math.nan, 0.0, 0.4)), RejectReason.NON_FINITE),
        (_s(v=(math.inf, 0.0, 0.0)), RejectReason.NON_FINITE),
        (_s(duration=0.0), RejectReason.DURATION_NOT_POSITIVE),
        (_s(duration=-0.01), RejectReason.DURATION_NOT_POSITIVE),
        (_s(duration=0.3), RejectReason.DURATION_TOO_LONG),
        (_s(p=(0.4, 0.0, -0.1)), RejectReason.OUTSIDE_WORKSPACE),
        (_s(p=(0.85, 0.0, 0.9)), RejectReason.OUTSIDE_WORKSPACE),  # box ok, beyond reach
        (_s(v=(2.0, 0.0, 0.0)), RejectReason.EXCEEDS_LIMITS),
        (_s(a=(0.0, 0.0, 20.0)), RejectReason.EXCEEDS_LIMITS),
        (_s(p=(0.5, 0.0, 0.4)), RejectReason.INFEASIBLE_JUMP),  # 10 cm from start in 10 ms
    ],
)
def test_bad_samples_are_rejected_with_their_reason(sample, reason):
    assert _validator().check(sample) is reason


def test_a_jump_is_judged_against_the_last_accepted_sample_and_elapsed_sim_time():
    v = _validator()
    assert v.check(_s(1)) is None
    assert v.check(_s(2, p=(0.43, 0.0, 0.4))) is RejectReason.INFEASIBLE_JUMP  # 3 m/s
    # the same place 30 ms later is reachable at 1.7 m/s
    assert v.check(_s(4, p=(0.43, 0.0, 0.4), t=0.04)) is None


def test_rebase_judges_the_next_sample_against_a_new_start():
    v = _validator()
    v.rebase((0.3, 0.0, 0.4))
    assert v.check(_s(1, p=(0.3, 0.0, 0.4))) is None


def test_with_an_admission_factor_livelier_samples_are_admitted_up_to_that_factor():
    """With a factor of 3 (StreamerConfig.admission_factor, 10 by default): 2 m/s, 20 m/s² and
    a jump at 3 m/s are admitted (the streamer follows them within the limits, not dropped);
    6 m/s, 40 m/s² and a jump at 6 m/s are refused as malformed, with their reason."""
    def validator() -> SampleValidator:
        return SampleValidator(PANDA, WORKSPACE, 0.25, START, limit_factor=3.0)

    for sample in (_s(v=(2.0, 0.0, 0.0)), _s(a=(0.0, 0.0, 20.0))):
        assert validator().check(sample) is None
    assert validator().check(_s(v=(6.0, 0.0, 0.0))) is RejectReason.EXCEEDS_LIMITS
    assert validator().check(_s(a=(0.0, 0.0, 40.0))) is RejectReason.EXCEEDS_LIMITS
    v = validator()
    assert v.check(_s(1)) is None
    assert v.check(_s(2, p=(0.43, 0.0, 0.4))) is None  # 3 m/s
    assert v.check(_s(3, p=(0.49, 0.0, 0.4))) is RejectReason.INFEASIBLE_JUMP  # 6 m/s
