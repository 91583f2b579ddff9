"""The README's worked model example (examples/mass_on_spring.py), a file outside the project
loaded by path as `-p model:=PATH` loads it: it rings at the frequency and decays at the rate
its parameters give, a changed parameter changes it, a misspelled one is refused by name."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.model import InteractiveModel

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "mass_on_spring.py"


def _ring(params: dict[str, float]) -> tuple[float, float, float]:
    """A 5 N push along x for 0.05 s, then free motion for 2 s: (damped frequency Hz, log
    decrement per period, largest x m)."""
    model = InteractiveModel.load(str(EXAMPLE), params)
    dt = model.step_size_s
    xs = []
    for i in range(round(2.05 / dt)):
        model.set_wrench([5.0 if i * dt < 0.05 else 0.0, 0.0, 0.0])
        model.step(1)
        xs.append(model.uip_state().position_m[0])
    x = np.array(xs[round(0.05 / dt):])
    peaks = [i for i in range(1, len(x) - 1) if x[i - 1] < x[i] >= x[i + 1] and x[i] > 0]
    period_s = float(np.mean(np.diff(peaks))) * dt
    decrement = float(np.mean(np.log(x[peaks[:-1]] / x[peaks[1:]])))
    return 1.0 / period_s, decrement, float(x.max())


@pytest.mark.parametrize("params", [{}, {"stiffness_n_m": 800.0}])
def test_the_example_rings_as_its_parameters_say(params):
    m, k, d = 1.0, params.get("stiffness_n_m", 400.0), 2.0
    w0, zeta = math.sqrt(k / m), d / (2.0 * math.sqrt(k * m))
    f_d = w0 * math.sqrt(1.0 - zeta * zeta) / (2.0 * math.pi)
    decrement = 2.0 * math.pi * zeta / math.sqrt(1.0 - zeta * zeta)
    f, delta, peak = _ring(params)
    print(f"k {k:.0f} N/m: {f:.3f} Hz (theory {f_d:.3f}), log decrement {delta:.4f} "
          f"(theory {decrement:.4f}), peak {peak * 1e3:.2f} mm")
    assert f == pytest.approx(f_d, rel=0.01)
    assert delta == pytest.approx(decrement, rel=0.05)


def test_a_misspelled_parameter_of_the_example_is_refused_by_name():
    with pytest.raises(ConfigError, match=r"unknown parameter\(s\) stifness_n_m; valid: "
                       r"damping_ns_m, mass_kg, stiffness_n_m"):
        InteractiveModel.load(str(EXAMPLE), {"stifness_n_m": 800.0})
