"""High-precision (mpmath) and certified (python-flint arb) tiers of the paper's chain.

Which of the paper's double-precision numbers mean anything? This subpackage recomputes the
whole chain of section 3 (motions, F, e', P, the scales, A(s), B(s'), row normalisation,
singular values) at a chosen number of decimal digits with mpmath, encloses the condition
numbers in certified arb intervals (first screened by rigorous float64 bounds, so that arb's
eigenvalue enclosures are computed only where those leave a comparison open), climbs the
precision ladder, and confirms (or flips) the double-precision comparisons of claims C1-C4.
"""

from selfcal.precise._arb import (
    ConditionEnclosure,
    certify_order,
    condition_enclosure,
    condition_enclosures,
    gram_eigenvalue_enclosures,
    summary_enclosure,
)
from selfcal.precise._certified import (
    monte_carlo_certified,
    monte_carlo_screened,
    simulate_certified,
)
from selfcal.precise._confirm import (
    OrderingCounts,
    confirm_monte_carlo,
    confirm_orderings,
    confirm_summaries,
    json_from_confirmation,
)
from selfcal.precise._ladder import LADDER_DIGITS, plot_precision_ladder, precision_ladder
from selfcal.precise._mp import (
    condition_number_precise,
    condition_numbers_precise,
    monte_carlo_precise,
    simulate_precise,
    singular_values_precise,
    working_precision,
)

__all__ = [
    "LADDER_DIGITS",
    "ConditionEnclosure",
    "OrderingCounts",
    "certify_order",
    "condition_enclosure",
    "condition_enclosures",
    "condition_number_precise",
    "condition_numbers_precise",
    "confirm_monte_carlo",
    "confirm_orderings",
    "confirm_summaries",
    "gram_eigenvalue_enclosures",
    "json_from_confirmation",
    "monte_carlo_certified",
    "monte_carlo_precise",
    "monte_carlo_screened",
    "plot_precision_ladder",
    "precision_ladder",
    "simulate_certified",
    "simulate_precise",
    "singular_values_precise",
    "summary_enclosure",
    "working_precision",
]
