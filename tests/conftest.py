"""Test-suite settings.

Hypothesis property tests run derandomized by default, so every run (CI included)
tries the same examples and the suite's result depends only on the code. Set
HYPOTHESIS_PROFILE=explore to search new random examples (more of them) locally.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=300)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
