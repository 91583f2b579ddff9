"""Settings for every test of the workspace: property-based tests run a fixed set of examples.

Hypothesis draws new examples on every run unless told otherwise, so a CI run could fail on an
example no earlier run tried (it did, 2026-12-13, in test_mock_panda). `derandomize` makes the
examples a function of the test alone: the same examples every run, locally and in CI. Explore
with new examples by running `pytest --hypothesis-profile=explore` (or HYPOTHESIS_PROFILE).
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
