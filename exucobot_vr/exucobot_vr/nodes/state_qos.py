"""QoS of the MbsState stream on the VR side (requested); mbs_sim offers a compatible profile.

Real time over retransmission: a state the network lost is superseded by the next one.

* best effort, keep last 1 -- never wait for, nor queue behind, an old state;
* deadline ``deadline_periods / state_rate_hz`` -- a gap of that length is a counted, logged
  *deadline missed* event (mbs_sim offers 2 periods; requested must be >= offered);
* liveliness AUTOMATIC with ``liveliness_lease_s`` -- a dead simulation process is noticed
  within the lease (*liveliness lost*), even though best effort sends no acknowledgements
  (mbs_sim offers 0.5 s; requested must be >= offered);
* no lifespan (a writer QoS; mbs_sim sets none): keep last 1 already gives the newest state, and
  a lifespan would drop that one whenever this mirror is starved or the PCs' clocks disagree.
"""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from exucobot_vr.errors import VrConfigError


def requested_state_qos(state_rate_hz: float, deadline_periods: float,
                        liveliness_lease_s: float) -> QoSProfile:
    if not state_rate_hz > 0.0:
        raise VrConfigError(f"state_rate_hz={state_rate_hz!r} must be > 0")
    if not deadline_periods >= 2.0:
        raise VrConfigError(f"deadline_periods={deadline_periods!r} must be >= 2 (mbs_sim offers "
                            "a deadline of 2 state periods; requested must be >= offered)")
    if not liveliness_lease_s >= 0.5:
        raise VrConfigError(f"liveliness_lease_s={liveliness_lease_s!r} must be >= 0.5 s (the "
                            "lease mbs_sim offers; requested must be >= offered)")
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
        deadline=Duration(nanoseconds=int(deadline_periods / state_rate_hz * 1e9)),
        liveliness=LivelinessPolicy.AUTOMATIC,
        liveliness_lease_duration=Duration(nanoseconds=int(liveliness_lease_s * 1e9)),
    )
