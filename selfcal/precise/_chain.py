"""The chain of section 3 on exact copies of a run's float64 inputs (shared machinery).

The high-precision and certified tiers never start from a double result: they take the
float64 *inputs* of a trial (the axis, angle and translation draws of :mod:`selfcal._random`,
K, a, d and the scale-noise draws) as exact and recompute everything from there, motion ->
F, e', P, s -> A(s), B(s') -> row normalisation, through the same geometry functions and
generated kernels as the double run (paper, section 3 and remark 3). This module holds what
both tiers share: the validation of precisions and of a Monte Carlo run's settings, the
drawing of the inputs, and the chain itself in mpmath or arb arithmetic.

mpmath's and python-flint's working precisions are process-wide settings: the tiers set and
restore them under :data:`_LOCK`, so they may be called from several threads (they then run
one at a time).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal

import flint
import mpmath
import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import rotation_from_axis_angle
from selfcal._linalg import CONDITION_KINDS, row_normalize
from selfcal._matrices import kruppa_matrix, quadric_matrix
from selfcal._simulate import (
    PAPER_A,
    PAPER_D,
    Simulation,
    _draw_plane,
    _motion_draws,
    perturb_scales,
    simulate,
    simulation_from_motion,
)
from selfcal._validation import distinct_names, positive_int

#: Smallest accepted working precision, in decimal digits: a float64 input (53 bits, 15.95
#: digits) is exact in mpmath only at 53 bits or more, and a "high" precision below double's is
#: no high-precision tier.
MIN_DIGITS = 16

#: The condition-number kinds (:data:`selfcal.CONDITION_KINDS`) and the two methods.
KINDS: tuple[str, ...] = tuple(CONDITION_KINDS)
METHODS: tuple[str, ...] = ("kruppa", "quadric")
Arithmetic = Literal["mpmath", "arb"]

#: Guards mpmath's and flint's process-wide working precisions (``working_precision`` of
#: the high-precision tier, :func:`_arb_precision` of the certified one).
_LOCK = threading.RLock()


def _digits(value: Any, name: str = "digits") -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < MIN_DIGITS:
        raise ValueError(
            f"{name}: expected an integer number of decimal digits >= {MIN_DIGITS} (more than"
            f" float64's ~16) but got {value!r}"
        )
    return int(value)


def _bits(value: Any, name: str = "prec") -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 53:
        raise ValueError(f"{name}: expected an integer number of bits >= 53 but got {value!r}")
    return int(value)


def _precisions(prec: Any, max_prec: Any) -> tuple[int, int]:
    prec, max_prec = _bits(prec), _bits(max_prec, "max_prec")
    if max_prec < prec:
        raise ValueError(f"max_prec: expected at least prec = {prec} bits but got {max_prec}")
    return prec, max_prec


@contextmanager
def _arb_precision(bits: int) -> Iterator[None]:
    """Run the enclosed python-flint arithmetic at ``bits`` bits (then restore), under the lock."""
    with _LOCK:
        old = flint.ctx.prec
        flint.ctx.prec = bits
        try:
            yield
        finally:
            flint.ctx.prec = old


def _objects(x: NDArray[Any], arithmetic: Arithmetic) -> NDArray[Any]:
    """float64 array -> object array of exact mpf / arb (call inside the precision context)."""
    convert = mpmath.mpf if arithmetic == "mpmath" else flint.arb
    return np.asarray(np.frompyfunc(convert, 1, 1)(np.asarray(x, dtype=np.float64)), dtype=object)


def _json_floats(x: NDArray[np.float64]) -> Any:
    return np.frompyfunc(lambda v: "inf" if v == np.inf else ("nan" if v != v else float(v)), 1, 1)(
        np.asarray(x, dtype=np.float64)
    ).tolist()


@dataclass(frozen=True)
class _Inputs:
    """The float64 inputs of a run's trials (taken as exact by the high-precision tiers)."""

    K: NDArray[np.float64]
    axis: NDArray[np.float64]
    angle: NDArray[np.float64]
    t: NDArray[np.float64]
    a: NDArray[np.float64]
    d: NDArray[np.float64]
    pairs: str
    seed: int
    settings: dict[str, Any]

    def subset(self, index: NDArray[np.intp]) -> _Inputs:
        a = self.a if self.a.ndim == 1 else self.a[index]
        d = self.d if self.d.ndim == 0 else self.d[index]
        return _Inputs(
            self.K,
            self.axis[index],
            self.angle[index],
            self.t[index],
            a,
            d,
            self.pairs,
            self.seed,
            self.settings,
        )


_SIMULATE_MOTION = ("K", "a", "d", "angle_range", "translation_scale", "translation_law", "pairs")


def _inputs(
    n_images: int,
    trials: int,
    seed: int,
    experiment: str,
    first_trial: int,
    motion: Mapping[str, Any],
) -> _Inputs:
    """Validate through :func:`selfcal.simulate` (one trial) and draw the float64 inputs."""
    unknown = sorted(set(motion) - set(_SIMULATE_MOTION))
    if unknown:
        raise ValueError(
            f"motion: expected keyword arguments from {list(_SIMULATE_MOTION)} but got {unknown}"
        )
    probe = simulate(
        n_images, trials, seed, experiment=experiment, first_trial=first_trial, **motion
    )
    st = probe.settings
    stop = first_trial + trials
    lo, hi = st["angle_range"]
    axis, angle, t = _motion_draws(
        n_images,
        seed,
        experiment,
        lo,
        hi,
        st["translation_scale"],
        st["translation_law"],
        first_trial,
        stop,
    )
    a = _draw_plane(motion.get("a", PAPER_A), "a", seed, experiment, first_trial, stop, (3,))
    d = _draw_plane(motion.get("d", PAPER_D), "d", seed, experiment, first_trial, stop, ())
    return _Inputs(
        np.asarray(probe.K, dtype=np.float64),
        axis,
        angle,
        t,
        np.asarray(a, dtype=np.float64),
        np.asarray(d, dtype=np.float64),
        st["pairs"],
        int(seed),
        dict(st),
    )


def _simulation(inputs: _Inputs, arithmetic: Arithmetic, settings: dict[str, Any]) -> Simulation:
    """The chain of :func:`selfcal.simulate` on exact copies of ``inputs`` (inside context)."""
    R = rotation_from_axis_angle(
        _objects(inputs.axis, arithmetic), _objects(inputs.angle, arithmetic)
    )
    return simulation_from_motion(
        _objects(inputs.K, arithmetic),
        R,
        _objects(inputs.t, arithmetic),
        a=_objects(inputs.a, arithmetic),
        d=_objects(inputs.d, arithmetic),
        pairs=inputs.pairs,  # type: ignore[arg-type]
        seed=inputs.seed,
        settings=settings,
    )


@dataclass(frozen=True)
class _Plan:
    """A monte_carlo run's settings, validated."""

    n_images: int
    trials: int
    seed: int
    experiment: str
    first_trial: int
    scale_noise: float
    noise_law: str
    normalize: bool
    kinds: tuple[str, ...]
    methods: tuple[str, ...]
    motion: dict[str, Any]

    def settings(self) -> dict[str, Any]:
        return {
            "n_images": self.n_images,
            "trials": self.trials,
            "first_trial": self.first_trial,
            "experiment": self.experiment,
            "scale_noise": self.scale_noise,
            "noise_law": self.noise_law,
            "normalize": self.normalize,
            "kinds": list(self.kinds),
            "methods": list(self.methods),
            **{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.motion.items()},
        }


_names = distinct_names


def _plan(
    n_images: int,
    trials: int,
    seed: int,
    experiment: str,
    first_trial: int,
    scale_noise: Any,
    noise_law: str,
    normalize: bool,
    kinds: Sequence[str],
    methods: Sequence[str],
    motion: Mapping[str, Any],
) -> _Plan:
    if isinstance(scale_noise, bool) or not isinstance(
        scale_noise, int | float | np.floating | np.integer
    ):
        raise ValueError(f"scale_noise: expected a non-negative level but got {scale_noise!r}")
    if not (np.isfinite(scale_noise) and scale_noise >= 0):
        raise ValueError(f"scale_noise: expected a non-negative level but got {scale_noise!r}")
    if noise_law not in ("std", "variance"):
        raise ValueError(f"noise_law: expected 'std' or 'variance' but got {noise_law!r}")
    return _Plan(
        n_images=positive_int(n_images, "n_images", 3),
        trials=positive_int(trials, "trials", 1),
        seed=int(seed),
        experiment=experiment,
        first_trial=positive_int(first_trial, "first_trial", 0),
        scale_noise=float(scale_noise),
        noise_law=noise_law,
        normalize=bool(normalize),
        kinds=_names(kinds, "kinds", KINDS),
        methods=_names(methods, "methods", METHODS),
        motion=dict(motion),
    )


def _planned_run(
    n_images: int,
    trials: int,
    seed: int,
    experiment: str,
    first_trial: int,
    scale_noise: Any,
    noise_law: str,
    normalize: bool,
    kinds: Sequence[str],
    methods: Sequence[str],
    motion: Mapping[str, Any],
) -> tuple[_Plan, _Inputs]:
    """A monte_carlo run's validated settings and the float64 inputs of its trials, as the
    high-precision and certified tiers redo them."""
    plan = _plan(
        n_images, trials, seed, experiment, first_trial, scale_noise, noise_law, normalize,
        kinds, methods, motion,
    )
    return plan, _inputs(
        plan.n_images, plan.trials, plan.seed, experiment, plan.first_trial, motion
    )


def _matrices(
    plan: _Plan, inputs: _Inputs, index: NDArray[np.intp], arithmetic: Arithmetic
) -> dict[str, NDArray[Any]]:
    """Row-normalised A(s) and B(s') of trials ``index`` (offsets into the run), as
    :func:`selfcal.monte_carlo` builds them, in ``arithmetic`` (call inside the context)."""
    sim = _simulation(inputs.subset(index), arithmetic, inputs.settings)
    out: dict[str, NDArray[Any]] = {}
    noise = dict(
        seed=plan.seed, experiment=plan.experiment, law=plan.noise_law, first_trial=plan.first_trial
    )
    for method in plan.methods:
        s = sim.s if method == "kruppa" else sim.s_quadric
        if plan.scale_noise > 0:
            # the noise of trial j is drawn for the whole run (the streams are keyed by trial),
            # then the trials asked for are picked: the same z_k as monte_carlo's
            full = np.full((plan.trials, s.shape[-1]), s.flat[0], dtype=object)
            s = perturb_scales(full, plan.scale_noise, **noise)[index]  # type: ignore[arg-type]
        M = kruppa_matrix(sim.F, sim.e, s) if method == "kruppa" else quadric_matrix(sim.P, s)
        out[method] = row_normalize(M) if plan.normalize else M
    return out
