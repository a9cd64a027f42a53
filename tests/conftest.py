"""Hypothesis profiles: ``dev`` (quick), ``ci`` (derived from Hypothesis' own ci profile, loaded
when CI is set), ``thorough`` (many examples; ``HYPOTHESIS_PROFILE=thorough``)."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

#: The general-position strategies (selfcal.testing.strategies) reject about half of their draws
#: by design (epipoles off the coordinate axes, rotation axes apart: measured 48 % of 673), so
#: Hypothesis's filtering health check, meant for accidental filters, fails a run by chance.
FILTERING_BY_DESIGN = [HealthCheck.filter_too_much]

settings.register_profile(
    "dev",
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, *FILTERING_BY_DESIGN],
)
settings.register_profile(
    "ci",
    parent=settings.get_profile("ci"),
    max_examples=60,
    deadline=None,
    suppress_health_check=FILTERING_BY_DESIGN,
)
settings.register_profile(
    "thorough",
    max_examples=2000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, *FILTERING_BY_DESIGN],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))
