from __future__ import annotations

import textwrap

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError, ExucobotBridgeError
from exucobot_bridge.model import (
    InteractiveModel,
    ModelBuildError,
    ModelConfig,
    ModelLoadError,
    ModelStateError,
    SystemStateArrays,
    WrenchError,
    bundled_model_names,
)


def write_model(tmp_path, name, body):
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(body))
    return str(path)


POINT_MASS_MODEL = """
    from exudyn.itemInterface import MarkerNodePosition, NodePoint, ObjectMassPoint
    from exucobot_bridge.model import ModelBuild

    calls = []

    def build(mbs, params):
        node = mbs.AddNode(NodePoint(referenceCoordinates=[0.0, 0.0, 0.0]))
        mbs.AddObject(ObjectMassPoint(mass=params.get("mass_kg", 1.0), nodeNumber=node))
        marker = mbs.AddMarker(MarkerNodePosition(nodeNumber=node))
        return ModelBuild(uip_marker=marker, name="free point mass", pre_step=calls.append)
"""


def test_bundled_models_are_listed():
    assert {"pendulum", "mass_spring_damper"} <= set(bundled_model_names())


def test_an_unknown_model_name_gives_an_error_naming_it_and_the_bundled_models():
    with pytest.raises(
        ModelLoadError, match=r"'no_such_model' not found; bundled models: .*pendulum"
    ):
        InteractiveModel.load("no_such_model")


def test_an_unknown_dotted_module_gives_an_error_naming_it():
    with pytest.raises(ModelLoadError, match=r"'my_lab\.no_such_model' not found"):
        InteractiveModel.load("my_lab.no_such_model")


def test_a_model_file_that_fails_to_import_gives_an_error_naming_the_file(tmp_path):
    path = write_model(tmp_path, "broken", "import numpy as np\nraise RuntimeError('oops')\n")
    with pytest.raises(ModelLoadError, match=r"broken\.py' failed to import: RuntimeError: oops"):
        InteractiveModel.load(path)


def test_a_missing_model_file_is_reported(tmp_path):
    with pytest.raises(ModelLoadError, match="does not exist"):
        InteractiveModel.load(str(tmp_path / "nothing.py"))


def test_a_module_without_build_is_rejected(tmp_path):
    path = write_model(tmp_path, "no_build", "def make(mbs):\n    pass\n")
    with pytest.raises(ModelLoadError, match=r"no_build\.py' has no function build"):
        InteractiveModel.load(path)


def test_a_build_that_raises_gives_an_error_naming_the_model(tmp_path):
    path = write_model(tmp_path, "raising", "def build(mbs, params):\n    raise KeyError('rod')\n")
    with pytest.raises(ModelBuildError, match=r"raising\.py'.*raised KeyError") as info:
        InteractiveModel.load(path)
    assert isinstance(info.value, ExucobotBridgeError)
    assert isinstance(info.value.__cause__, KeyError)


def test_a_build_that_returns_the_wrong_type_is_rejected(tmp_path):
    path = write_model(tmp_path, "wrong_return", "def build(mbs, params):\n    return 3\n")
    with pytest.raises(ModelBuildError, match="must return a ModelBuild, got int"):
        InteractiveModel.load(path)


def test_a_uip_marker_that_does_not_exist_is_rejected(tmp_path):
    body = """
        from exucobot_bridge.model import ModelBuild
        def build(mbs, params):
            return ModelBuild(uip_marker=7)
    """
    with pytest.raises(ModelBuildError, match="uip_marker 7 does not exist"):
        InteractiveModel.load(write_model(tmp_path, "no_marker", body))


def test_an_unsupported_uip_marker_type_lists_the_supported_ones(tmp_path):
    body = """
        from exudyn.itemInterface import MarkerNodeCoordinate, NodePoint, ObjectMassPoint
        from exucobot_bridge.model import ModelBuild
        def build(mbs, params):
            node = mbs.AddNode(NodePoint())
            mbs.AddObject(ObjectMassPoint(mass=1.0, nodeNumber=node))
            marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=0))
            return ModelBuild(uip_marker=marker)
    """
    with pytest.raises(
        ModelBuildError, match=r"MarkerNodeCoordinate; choose one of: .*MarkerBodyRigid"
    ):
        InteractiveModel.load(write_model(tmp_path, "coordinate_marker", body))


def test_a_model_loaded_from_a_file_path_gets_its_params_and_steps(tmp_path):
    model = InteractiveModel.load(
        write_model(tmp_path, "point", POINT_MASS_MODEL), {"mass_kg": 2.0}
    )
    model.set_wrench([0.0, 0.0, 4.0])  # a = 2 m/s²
    model.advance_to(1.0)
    state = model.uip_state()
    assert state.sim_time_s == pytest.approx(1.0)
    assert state.position_m[2] == pytest.approx(0.5 * 2.0 * 1.0**2, rel=1e-6)
    assert state.velocity_m_s[2] == pytest.approx(2.0, rel=1e-9)
    assert state.acceleration_m_s2[2] == pytest.approx(2.0, rel=1e-9)


def test_the_pre_step_hook_runs_once_per_step_with_the_time_the_step_reaches(tmp_path):
    model = InteractiveModel.load(write_model(tmp_path, "hooked", POINT_MASS_MODEL))
    framework_calls = []
    model.add_pre_step_hook(framework_calls.append)
    model.step(3)
    model.advance_to(0.0055)
    assert model.steps_taken == 5
    import exucobot_user_model_hooked as user_module  # registered by the file loader

    assert len(user_module.calls) == 5
    assert framework_calls == user_module.calls
    np.testing.assert_allclose(framework_calls, [0.001, 0.002, 0.003, 0.004, 0.005], atol=1e-12)


def test_advance_to_stops_at_the_last_step_point_not_after_the_target():
    model = InteractiveModel.load("pendulum")
    assert model.advance_to(0.0339) == 33
    assert model.sim_time_s == pytest.approx(0.033)
    assert model.advance_to(0.01) == 0
    assert model.advance_to(0.066) == 33  # 66 ms is a step point, reached despite rounding
    assert model.steps_taken == 66


def test_exported_state_applied_to_a_second_build_reproduces_the_uip(tmp_path):
    source = InteractiveModel.load("pendulum")
    source.set_wrench([2.0, 5.0, 0.0])
    source.advance_to(0.4)
    mirror = InteractiveModel.load("pendulum")
    state = source.system_state()
    mirror.apply_system_state(state)
    np.testing.assert_allclose(
        mirror.uip_state().position_m, source.uip_state().position_m, atol=1e-15
    )
    np.testing.assert_allclose(
        mirror.uip_state().velocity_m_s, source.uip_state().velocity_m_s, atol=1e-15
    )
    assert mirror.sim_time_s == pytest.approx(0.4)
    assert mirror.is_mirror
    with pytest.raises(ModelStateError, match="is a mirror"):
        mirror.step(1)


def test_a_state_survives_a_round_trip_through_plain_lists():
    source = InteractiveModel.load("pendulum", {"initial_angle_x_rad": 0.3})
    source.advance_to(0.2)
    state = source.system_state()
    as_message = [
        list(map(float, a))
        for a in (state.ode2, state.ode2_t, state.ode1, state.algebraic, state.data)
    ]
    mirror = InteractiveModel.load("pendulum", {"initial_angle_x_rad": 0.3})
    mirror.apply_system_state(SystemStateArrays.from_arrays(*as_message, state.sim_time_s))
    np.testing.assert_allclose(
        mirror.uip_state().position_m, source.uip_state().position_m, atol=1e-15
    )


def test_a_state_from_another_model_is_rejected_with_both_sizes():
    state = InteractiveModel.load("pendulum").system_state()
    other = InteractiveModel.load("mass_spring_damper")
    with pytest.raises(ModelStateError, match=r"state sizes .* do not match this system"):
        other.apply_system_state(state)


def test_applying_a_state_to_an_integrating_model_is_refused():
    model = InteractiveModel.load("pendulum")
    model.step(1)
    with pytest.raises(ModelStateError, match="has integrated"):
        model.apply_system_state(model.system_state())


@pytest.mark.parametrize("force", [[np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [1.0, 2.0]])
def test_an_invalid_force_is_refused_and_the_previous_force_kept(force):
    model = InteractiveModel.load("pendulum")
    model.set_wrench([0.0, 1.0, 0.0])
    with pytest.raises(WrenchError, match="pendulum"):
        model.set_wrench(force)
    np.testing.assert_array_equal(model.applied_force_mbs_n, [0.0, 1.0, 0.0])


def test_the_model_rotation_defaults_to_identity():
    np.testing.assert_array_equal(
        InteractiveModel.load("pendulum").rotation_base_from_mbs, np.eye(3)
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"locked_axes": ("w",)}, "locked_axes: unknown axis 'w'; choose from: x, y, z"),
        ({"locked_axes": ("x", "x")}, "duplicate"),
        ({"step_size_s": 0.0}, r"step_size_s must be in \(0, 0.1\]"),
        ({"spectral_radius": 1.5}, r"spectral_radius must be in \[0, 1\]"),
    ],
)
def test_invalid_model_config_names_the_field(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        ModelConfig(**kwargs)
