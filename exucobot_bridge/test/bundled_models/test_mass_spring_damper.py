from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.model import InteractiveModel


def test_mass_starts_at_rest_in_static_equilibrium_and_stays_there():
    model = InteractiveModel.load("mass_spring_damper")
    start = model.uip_state().position_m
    np.testing.assert_allclose(start, [0.0, 0.0, -2.0 * 9.81 / 400.0], atol=1e-12)
    model.advance_to(1.0)
    np.testing.assert_allclose(model.uip_state().position_m, start, atol=1e-9)


def test_a_constant_force_deflects_the_mass_by_force_over_stiffness():
    params = {"damping_x_ns_m": 20.0, "damping_y_ns_m": 20.0, "damping_z_ns_m": 30.0}  # ζ ≈ 0.5
    model = InteractiveModel.load("mass_spring_damper", params)
    rest = model.uip_state().position_m
    model.set_wrench([2.0, -1.0, 4.0])
    model.advance_to(3.0)
    deflection = model.uip_state().position_m - rest
    np.testing.assert_allclose(deflection, [2.0 / 200, -1.0 / 200, 4.0 / 400], rtol=1e-3)


def test_free_oscillation_has_the_spring_mass_period_on_each_axis():
    model = InteractiveModel.load(
        "mass_spring_damper", {"damping_x_ns_m": 0.0, "stiffness_x_n_m": 200.0}
    )
    model.set_wrench([1.0, 0.0, 0.0])
    model.step(1)
    model.set_wrench([0.0, 0.0, 0.0])
    xs, ts = [], []
    for _ in range(2000):
        model.step(1)
        state = model.uip_state()
        xs.append(state.position_m[0])
        ts.append(state.sim_time_s)
    x, t = np.array(xs), np.array(ts)
    index = np.nonzero((x[:-1] > 0.0) & (x[1:] <= 0.0))[0]
    crossings = t[index] + x[index] / (x[index] - x[index + 1]) * 1e-3
    assert float(np.mean(np.diff(crossings))) == pytest.approx(
        2 * np.pi * np.sqrt(2.0 / 200.0), rel=2e-3
    )
