"""Test-wide settings: Hypothesis draws the same examples on every run (CI is reproducible).

``HYPOTHESIS_PROFILE=explore`` draws new random examples instead, to search for inputs the fixed
examples miss (a denormal mask resolution was found that way).
"""

import os

from hypothesis import settings

settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
