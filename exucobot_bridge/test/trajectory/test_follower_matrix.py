"""The follower's invariant over a generated matrix of models livelier than the robot
(harness/follower_matrix.py), in simulated time, with the real loop and mock Panda: the
measured end effector never goes beyond the range the reference covered by more than 3 mm on
any axis; no robot error, no sample refused; once the model is renderable again the command
is back within 1 mm of the reference. How close it stays to the reference, against the
offline optimum, is benchmarks/bench_follower.py's: the claim "x 1.3 + 3 mm of the optimum"
does not hold for it yet (CHANGELOG)."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.harness.follower_matrix import (
    RUN_S,
    SAMPLE_S,
    admissible,
    beyond_range_m,
    follow,
    generated_models,
    renderable_for_the_last_second,
)

CASES = 10
MODELS = [m for m in generated_models(CASES * 2) if admissible(m)][:CASES]


def test_the_generated_matrix_holds_lively_models_beyond_the_robots_limits():
    """Not a set of easy cases: most ask more than the follower's limits at the ready pose
    (a box of 0.9/sqrt(3) of the worst-direction norms: about 0.3 m/s and 1.2 m/s² there)."""
    assert len(MODELS) == CASES
    lively = 0
    for model in MODELS:
        t = np.arange(0.0, RUN_S, SAMPLE_S)
        _, v, a = model.reference(t, np.zeros(3))
        lively += np.abs(a).max() > 1.5 or np.abs(v).max() > 0.35
    assert lively >= CASES // 2, lively


@pytest.mark.parametrize("index", range(CASES))
def test_the_follower_never_takes_the_robot_beyond_the_range_the_model_covered(index: int):
    model = MODELS[index]
    run = follow(model)
    assert run.fault == "" and run.rejected == 0, (model, run.fault, run.rejected)
    beyond = beyond_range_m(run)
    assert max(beyond) <= 3e-3, (model, beyond)
    if renderable_for_the_last_second(run):
        gap = np.linalg.norm(run.commanded_m[-1] - run.reference_m[-1])
        assert gap < 1e-3, (model, gap)



def test_pursue_leaves_the_range_on_the_same_matrix():
    """The check above fails for the catch-up design's pursuit (the default) on the matrix:
    case 8 goes about 20 mm beyond where the model went (bench_follower.py: 3 of 14 cases
    beyond 3 mm, up to 30 mm) -- the invariant is the follower's, not the matrix's."""
    assert max(beyond_range_m(follow(MODELS[8], "pursue"))) > 3e-3
