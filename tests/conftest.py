"""Test-suite settings shared by every test module."""

import os

from hypothesis import settings

# CI runs the property tests on a fixed sequence of examples so that a green run stays green; developers get
# fresh random examples each run (and hypothesis's example database replays any failure it found).
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
