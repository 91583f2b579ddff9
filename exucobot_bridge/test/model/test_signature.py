"""The model signature MbsState carries: equal for equal models, different otherwise."""

from __future__ import annotations

from exucobot_bridge.model.signature import model_signature


def test_signature_lists_the_given_parameters_sorted() -> None:
    assert model_signature("pendulum", {}) == "pendulum"
    assert model_signature("pendulum", {"tip_mass_kg": 6, "length_m": 0.5}) == \
        "pendulum length_m=0.5 tip_mass_kg=6.0"


def test_signatures_differ_by_model_and_by_value() -> None:
    base = model_signature("pendulum", {"length_m": 0.5})
    assert base != model_signature("pendulum", {"length_m": 0.7})
    assert base != model_signature("mass_spring_damper", {"length_m": 0.5})
    assert base == model_signature("pendulum", {"length_m": 0.5000})
