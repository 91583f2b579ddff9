"""One reference sample of the interaction point, as sent by the simulation.

A sample is the state the robot should reach at the end of its segment: it closes a segment of
`duration_s` (simulation time) that starts at the previous sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

Vector3 = tuple[float, float, float]
ZERO3: Vector3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class ReferenceSample:
    """Reference state at the end of one segment, in the robot base frame.

    sequence: monotonically increasing message counter of the producer.
    sim_time_s: simulation time of this state.
    duration_s: simulation time from the previous sample to this one (the segment length).
    stamp_ns: producer wall-clock stamp (integer ns), for latency statistics only.
    position_base_m, velocity_base_m_s, acceleration_base_m_s2, jerk_base_m_s3: 3-vectors.
    """

    sequence: int
    sim_time_s: float
    duration_s: float
    stamp_ns: int
    position_base_m: Vector3
    velocity_base_m_s: Vector3 = ZERO3
    acceleration_base_m_s2: Vector3 = ZERO3
    jerk_base_m_s3: Vector3 = ZERO3

    @staticmethod
    def from_arrays(
        sequence: int,
        sim_time_s: float,
        duration_s: float,
        stamp_ns: int,
        position_base_m: object,
        velocity_base_m_s: object = ZERO3,
        acceleration_base_m_s2: object = ZERO3,
        jerk_base_m_s3: object = ZERO3,
    ) -> ReferenceSample:
        """Build a sample from any 3-element sequences (lists, numpy arrays)."""
        return ReferenceSample(
            int(sequence),
            float(sim_time_s),
            float(duration_s),
            int(stamp_ns),
            _vec3(position_base_m),
            _vec3(velocity_base_m_s),
            _vec3(acceleration_base_m_s2),
            _vec3(jerk_base_m_s3),
        )


def _vec3(values: object) -> Vector3:
    x, y, z = cast("Sequence[float]", values)
    return (float(x), float(y), float(z))
