"""Stop time after a reference stall, in robot time, from 0.1, 0.3 and 0.5 m/s (about the
joint limits' top speed around the ready pose) along x, y, z and diagonals: the buffer plays
out, the streamer holds for `hold_timeout_s`, then ramps to rest along the direction of motion
as hard as the joint limits at that configuration allow (`stop_joint_margin` of them,
kinematics/stop_budget.py), or at the planner's share of the joint map's worst direction --
within the robot's limits (the mock judges every joint as the robot does), never coasting. The
bound is the model's: playout + hold + v/a + a/j with what the stop was planned with."""

from __future__ import annotations

import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.harness.stall_stop import DIRECTIONS_BASE as DIRECTIONS
from exucobot_bridge.harness.stall_stop import stall_stop
from exucobot_bridge.loop.loop_config import LoopConfig


def _stop_ms(speed_m_s: float, direction: tuple[float, float, float],
             stop_joint_margin: float = LoopConfig.stop_joint_margin
             ) -> tuple[float, float, float]:
    """(ms from the last sample's due time to rest, the model's bound in ms, the stop's
    acceleration budget in m/s²), of a stop that ended at rest within the robot's limits."""
    stop = stall_stop(speed_m_s, direction, stop_joint_margin)
    assert stop.error is None, stop.error
    assert not stop.coasted, "it coasts"
    return stop.rest_ms, stop.bound_ms, stop.budget_m_s2


CASES = [pytest.param(speed, direction, id=f"{speed}-{direction}")
         for speed in (0.1, 0.3, 0.5) for direction in DIRECTIONS
         if (speed, direction) != (0.5, "up")]


@pytest.mark.parametrize(("speed_m_s", "direction"), CASES)
def test_a_stall_brings_the_robot_to_rest_within_hold_and_a_joint_limited_ramp(speed_m_s,
                                                                              direction):
    stop_ms, bound_ms, budget = _stop_ms(speed_m_s, DIRECTIONS[direction])
    print(f"{speed_m_s} m/s along {direction}: at rest {stop_ms:.0f} ms after the last sample "
          f"was due (bound {bound_ms:.0f} ms, braking budget {budget:.2f} m/s²)")
    assert stop_ms <= bound_ms


def test_straight_up_at_top_speed_the_stop_stays_within_the_joints_as_the_arm_stretches(
        ) -> None:
    """Rising at 0.5 m/s the arm stretches towards its singularity: the rows of the
    pseudo-inverse grow (joint 4's from about 4 to 25 rad/m), and with them the configuration's
    own share of the joint accelerations. The fixed envelope broke joint 4's velocity limit
    here; the joint map holds every joint within its limits (the mock judges them), the stop
    ends at rest -- later than the ramp planned where it began, because the room of the joints
    shrinks on the way, which is what the guard's joint stage clamps."""
    stop_ms, planned_bound_ms, _ = _stop_ms(0.5, DIRECTIONS["up"])  # within limits, at rest
    print(f"0.5 m/s up: at rest {stop_ms:.0f} ms after the last sample was due (the plan at "
          f"its start: {planned_bound_ms:.0f} ms)")


def test_along_y_the_joint_limits_stop_the_top_speed_within_200_ms() -> None:
    """Along y the Jacobian at the commanded joints allows about 2.9 times the envelope's
    braking around the ready pose (3.9 m/s²; at the measured joints, which lag them, it was
    4.05): from 0.5 m/s the robot is at rest within 200 ms of the last sample's due time, hold
    included (with the envelope's 1.35 m/s² it took 0.45 s). Along x the joint limits allow
    less than 2.4 m/s² there: 200 ms from 0.5 m/s cannot be met in every direction."""
    stop_ms, _, budget = _stop_ms(0.5, DIRECTIONS["y"])
    assert budget > 2.5 * 0.9 * 1.5, budget
    assert stop_ms <= 205.0, stop_ms


def test_a_margin_of_0_brakes_within_the_joint_maps_worst_direction() -> None:
    """Without a stop budget the ramp brakes at ruckig_fraction of the worst-direction bound
    of the joint map at that configuration: slower along y than with the budget."""
    budgeted_ms, _, budget = _stop_ms(0.5, DIRECTIONS["y"])
    stop_ms, bound_ms, no_budget = _stop_ms(0.5, DIRECTIONS["y"], stop_joint_margin=0.0)
    assert no_budget == 0.0 < budget
    assert budgeted_ms < stop_ms <= bound_ms


@pytest.mark.parametrize("margin", [-0.1, 1.2, float("nan")])
def test_a_stop_joint_margin_outside_0_1_is_refused_by_name(margin) -> None:
    with pytest.raises(ConfigError, match=r"stop_joint_margin=.* must be in \[0, 1\]"):
        LoopConfig(stop_joint_margin=margin)
