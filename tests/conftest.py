"""Shared test settings.

Hypothesis draws its examples from a fixed sequence ("ci" profile, derandomized), so that the suite on a
clean clone passes or fails the same way every time. `pytest --hypothesis-profile=explore` draws fresh
random examples instead, for hunting new failures (then add what it finds as a fixed example).
"""

from hypothesis import settings

settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("ci")
