"""The paper's simulation (section 3.3): random motions, exact F, e', P and scales."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from selfcal._geometry import (
    dual_quadric_from_homography,
    epipole_from_motion,
    fundamental_from_motion,
    homography_from_plane,
    kruppa_scale_from_intrinsics,
    projective_cameras_from_motion,
    rotation_from_axis_angle,
)
from selfcal._linalg import _object_sqrt
from selfcal._motions import MOTIONS, depart_motions, family_motion_draws
from selfcal._random import trial_draws
from selfcal._validation import EPS, as_array, camera_matrix, positive_int

__all__ = [
    "PAPER_K",
    "PAPER_A",
    "PAPER_D",
    "Simulation",
    "simulate",
    "simulation_from_motion",
    "perturb_scales",
    "image_pairs",
]

#: The intrinsics of section 3.3.
PAPER_K: NDArray[np.float64] = np.array([[1200.0, 0.2, 512.0], [0.0, 1200.0, 384.0], [0.0, 0.0, 1.0]])
#: The plane at infinity in the projective frame, section 3.3.
PAPER_A: NDArray[np.float64] = np.array([-0.0057, 0.002, -0.2374])
#: The last entry of H, section 3.3 ("d = 0.2^2").
#: (0.2**2 in floating point is 0.04000000000000001; the paper means 0.2^2 = 1/25 exactly.)
PAPER_D: float = 0.04

PairsMode = Literal["first", "all"]

#: A relative translation t_j - R_ij t_i below this many eps times |t_i| + |t_j| is rounding:
#: the product and the difference cost a few ulps of the larger of the two translations.
SAME_CENTRE_FACTOR = 16


def image_pairs(n_images: int, pairs: PairsMode = "first") -> tuple[tuple[int, int], ...]:
    """The image pairs (1-based) used on the Kruppa side.

    ``"first"``: (1, k) for k = 2..n, the appendix's pairs (e'_k is the image of camera 1's
    centre in image k). ``"all"``: every (i, j) with i < j, in lexicographic order.
    """
    if pairs == "first":
        return tuple((1, k) for k in range(2, n_images + 1))
    if pairs == "all":
        return tuple((i, j) for i in range(1, n_images + 1) for j in range(i + 1, n_images + 1))
    raise ValueError(f"pairs: expected 'first' or 'all' but got {pairs!r}")


@dataclass(frozen=True)
class Simulation:
    """Exact two-view and projective data for a batch of trials (section 3.3).

    Attributes
    ----------
    K : ndarray (3, 3) or (trials, 3, 3)
        Intrinsics, K33 = 1.
    R, t : ndarray (trials, n-1, 3, 3) and (trials, n-1, 3)
        Motion of image k = 2..n relative to image 1: camera k is ``K [R | t]``, camera 1 is
        ``K [I | 0]``.
    F, e : ndarray (trials, m, 3, 3) and (trials, m, 3)
        Fundamental matrices ``F = K^-T [t]_x R K^-1`` and epipoles ``e' = K t`` of the pairs in
        :attr:`pairs` (m = n-1 for the paper's pairs (1, k)).
    s : ndarray (trials, m)
        Kruppa scales ``1 / det(K)^2`` (eq. (1)).
    H : ndarray (4, 4) or (trials, 4, 4)
        ``[[K^-1, 0], [a^T, d]]``, projective to Euclidean.
    P : ndarray (trials, n-1, 3, 4)
        Projective cameras ``K [R | t] H`` of images 2..n (camera 1 is ``[I | 0]``).
    s_quadric : ndarray (trials, n-1)
        Quadric scales ``s'`` (1 for this H, eq. (3)).
    Omega : ndarray (4, 4) or (trials, 4, 4)
        The true absolute dual quadric ``H^-1 diag(1,1,1,0) H^-T``; its upper-left 3x3 is K K^T.
    pairs : tuple of (int, int)
        1-based image pairs of F, e and s.
    seed : int or None
        The seed the motions were drawn with (None for given motions).
    settings : dict
        Every parameter of the draw, for JSON output.
    """

    K: NDArray[Any]
    R: NDArray[Any]
    t: NDArray[Any]
    F: NDArray[Any]
    e: NDArray[Any]
    s: NDArray[Any]
    H: NDArray[Any]
    P: NDArray[Any]
    s_quadric: NDArray[Any]
    Omega: NDArray[Any]
    pairs: tuple[tuple[int, int], ...]
    seed: int | None = None
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def C(self) -> NDArray[Any]:
        """``K K^T`` (the image of the absolute dual conic), (3, 3) or (trials, 3, 3)."""
        return self.K @ np.swapaxes(self.K, -1, -2)

    @property
    def trials(self) -> int:
        return int(self.R.shape[0])

    @property
    def n_images(self) -> int:
        return int(self.R.shape[-3]) + 1


def pair_motions(
    R: NDArray[Any], t: NDArray[Any], index: tuple[tuple[int, int], ...]
) -> tuple[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[np.intp], NDArray[np.intp]]:
    """Relative motions of the image pairs ``index`` (1-based (i, j)) from the motions (R, t)
    of images 2..n relative to image 1: ``R_ij = R_j R_i^T``, ``t_ij = t_j - R_ij t_i``.

    Returns ``R_pair, t_pair`` and, for checks, ``t_all`` (every image's t, image 1's = 0) and
    the 0-based image indices ``i, j`` of each pair.
    """
    eye = np.broadcast_to(np.eye(3, dtype=R.dtype), R.shape[:-3] + (1, 3, 3))
    R_all = np.concatenate([eye, R], axis=-3)
    t_all = np.concatenate([np.zeros(t.shape[:-2] + (1, 3), dtype=t.dtype), t], axis=-2)
    i = np.array([p[0] - 1 for p in index])
    j = np.array([p[1] - 1 for p in index])
    R_pair = R_all[..., j, :, :] @ np.swapaxes(R_all[..., i, :, :], -1, -2)
    t_pair = t_all[..., j, :] - (R_pair @ t_all[..., i, :, None])[..., 0]
    return R_pair, t_pair, t_all, i, j


def simulation_from_motion(
    K: Any,
    R: Any,
    t: Any,
    *,
    a: Any = PAPER_A,
    d: Any = PAPER_D,
    pairs: PairsMode = "first",
    seed: int | None = None,
    settings: dict[str, Any] | None = None,
) -> Simulation:
    """Exact F, e', s, P, s' and Omega* for given motions (section 3.3).

    Parameters
    ----------
    K : array_like (3, 3) or (trials, 3, 3)
        Intrinsics: upper triangular, K33 != 0.
    R, t : array_like (trials, n-1, 3, 3) and (trials, n-1, 3)
        Motions of images 2..n relative to image 1 (n >= 3). A zero translation, or a zero
        relative translation between two images of ``pairs``, is an error (F = 0).
    a, d : array_like (3,) / () or per trial (trials, 3) / (trials,)
        The plane at infinity and the last entry of H.
    pairs : {"first", "all"}
        See :func:`image_pairs`.
    """
    K = camera_matrix(K)
    R = as_array(R, "R", (None, None, 3, 3))
    t = as_array(t, "t", (None, None, 3))
    if R.shape[:-2] != t.shape[:-1]:
        raise ValueError(
            f"t: expected shape {R.shape[:-2] + (3,)} to match R of shape {R.shape} but got"
            f" {t.shape}"
        )
    n_images = R.shape[-3] + 1
    if n_images < 3:
        raise ValueError(
            f"R: expected motions of at least 2 images besides image 1 (n_images >= 3) but got"
            f" n_images = {n_images}"
        )
    index = image_pairs(n_images, pairs)
    Kb = K if K.ndim == 2 else K[:, None]
    if pairs == "first":
        R_pair, t_pair = R, t
    else:
        R_pair, t_pair, t_all, i, j = pair_motions(R, t, index)
        if t_pair.dtype != object:
            # images i and j with one centre: t_pair is rounding, not a translation (F noise)
            size = np.abs(t_all[..., j, :]).max(axis=-1) + np.abs(t_all[..., i, :]).max(axis=-1)
            same = np.abs(t_pair).max(axis=-1) <= SAME_CENTRE_FACTOR * EPS * size
            if np.any(same):
                where = tuple(int(v) for v in np.argwhere(same)[0])
                raise ValueError(
                    "t: expected distinct camera centres for every pair but images"
                    f" {index[where[-1]]} have the same centre (relative translation at rounding"
                    f" level) at index {where}: F = 0 and e' = 0 for that pair"
                )
    F = fundamental_from_motion(Kb, R_pair, t_pair)
    e = epipole_from_motion(Kb, t_pair)
    s = np.broadcast_to(kruppa_scale_from_intrinsics(Kb), F.shape[:-2]).copy()
    a = as_array(a, "a", (3,))
    d = as_array(d, "d", ())
    H = homography_from_plane(K, a, d)
    Hb = H if H.ndim == 2 else H[:, None]
    P = projective_cameras_from_motion(Kb, R, t, Hb)
    one = np.ones(P.shape[:-2], dtype=P.dtype) if P.dtype != object else np.full(
        P.shape[:-2], P.flat[0] * 0 + 1, dtype=object
    )
    return Simulation(
        K=K,
        R=R,
        t=t,
        F=F,
        e=e,
        s=s,
        H=H,
        P=P,
        s_quadric=one,
        Omega=dual_quadric_from_homography(H),
        pairs=index,
        seed=seed,
        settings=dict(settings or {}),
    )


def _draw_plane(
    value: Any, name: str, seed: int, experiment: str, start: int, stop: int, shape: tuple[int, ...]
) -> Any:
    if isinstance(value, str):
        if value != "random":
            raise ValueError(f"{name}: expected an array or 'random' but got {value!r}")
        z = trial_draws(seed, experiment, f"plane-{name}", 0, shape, start, stop)
        if name == "d":
            # |d| log-normal around 1, random sign: never 0, spans about two decades
            u = trial_draws(seed, experiment, "plane-d-sign", 0, (), start, stop, "uniform")
            sign = np.where(u < 0.5, -1.0, 1.0)
            return sign * np.exp(z)
        return z
    return value


def _motion_draws(
    n_images: int,
    seed: int,
    experiment: str,
    lo: float,
    hi: float,
    translation_scale: float,
    translation_law: str,
    start: int,
    stop: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The float64 inputs of :func:`simulate`'s trials ``start .. stop-1``: axes (T, n-1, 3)
    (not normalised), angles (T, n-1) and translations (T, n-1, 3). The high-precision tier
    (:func:`selfcal.precise.simulate_precise`) takes these same numbers as exact."""
    axes, angles, translations = [], [], []
    for image in range(2, n_images + 1):
        axes.append(trial_draws(seed, experiment, "axis", image, (3,), start, stop))
        u = trial_draws(seed, experiment, "angle", image, (), start, stop, "uniform")
        angles.append(lo + (hi - lo) * u)
        z = trial_draws(seed, experiment, "translation", image, (3,), start, stop)
        if translation_law == "sphere":
            z = z / np.linalg.norm(z, axis=-1, keepdims=True)
        translations.append(translation_scale * z)
    return np.stack(axes, axis=1), np.stack(angles, axis=1), np.stack(translations, axis=1)


def simulate(
    n_images: int,
    trials: int,
    seed: int,
    *,
    experiment: str = "simulate",
    K: Any = PAPER_K,
    a: Any = PAPER_A,
    d: Any = PAPER_D,
    angle_range: tuple[float, float] = (0.0, np.pi),
    translation_scale: float = 1.0,
    translation_law: Literal["gaussian", "sphere"] = "gaussian",
    pairs: PairsMode = "first",
    first_trial: int = 0,
    motion: str = "general",
    departure: float = 0.0,
) -> Simulation:
    """Draw ``trials`` random motions of ``n_images`` images and build the exact data (sec. 3.3).

    The paper says only that "n rotation axes, n rotation angles and n translations are drawn at
    random"; it gives no distributions and no unit. selfcal's choices, all parameters:

    * image 1 is the reference frame (camera ``K [I | 0]``, which the quadric side's H
      requires), so n - 1 relative motions are drawn;
    * axis uniform on the unit sphere (a normalised standard normal 3-vector);
    * angle uniform on ``angle_range`` radians, default ``(0, pi)``: every rotation magnitude
      (an angle in (pi, 2 pi) about u is one in (0, pi) about -u);
    * translation ``translation_scale * z``: ``z`` standard normal in R^3 (``"gaussian"``) or
      uniform on the unit sphere (``"sphere"``); the unit is that of the world frame, which the
      paper does not give (it matters for the quadric side only, remark 1).

    Parameters
    ----------
    n_images : int, >= 3
        Images per trial (the paper: 3 in section 4, 3 to 6 in section 5).
    trials : int, >= 1
        Independent trials.
    seed : int
        Root seed. Draws come from generators keyed by (seed, experiment, stream, image, trial),
        see :mod:`selfcal._random`: a trial's motion does not depend on ``trials`` or on
        ``n_images`` beyond its own images.
    experiment : str
        Name of the experiment, part of every generator's key.
    K : array_like (3, 3)
        Intrinsics; default the paper's ``[[1200, 0.2, 512], [0, 1200, 384], [0, 0, 1]]``.
    a, d : array_like or "random"
        Plane at infinity and H44; default the paper's ``a = (-0.0057, 0.002, -0.2374)``,
        ``d = 0.2^2``. ``"random"`` draws per trial: ``a`` standard normal, ``d = +-exp(z)``.
    pairs : {"first", "all"}
        Kruppa pairs, see :func:`image_pairs`.
    first_trial : int
        Index of the first trial: ``simulate(n, k, seed, first_trial=j)`` returns trials
        ``j .. j+k-1`` of the same run, for chunked and parallel runs.
    motion : str
        The motion family, one of :data:`selfcal._motions.MOTIONS`: ``"general"`` (the draw
        above; the default) or a critical family (``pure_translation``, ``parallel_axes``,
        ``planar``, ``orbital``, ``fixating``, ``half_turns``, see :mod:`selfcal._motions`).
    departure : float >= 0
        Radians by which every camera k >= 2 is turned about its own centre away from the
        family (0: exactly in it); see :func:`selfcal._motions.depart_motions`. Must be 0 for
        ``"general"``, which is no family.

    Returns
    -------
    Simulation
    """
    n_images = positive_int(n_images, "n_images", 3)
    trials = positive_int(trials, "trials", 1)
    first_trial = positive_int(first_trial, "first_trial", 0)
    stop = first_trial + trials
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer but got {seed!r}")
    lo, hi = (float(v) for v in angle_range)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo <= hi):
        raise ValueError(f"angle_range: expected 0 <= low <= high (radians) but got {angle_range!r}")
    if not (np.isfinite(translation_scale) and translation_scale > 0):
        raise ValueError(f"translation_scale: expected a positive number but got {translation_scale!r}")
    if translation_law not in ("gaussian", "sphere"):
        raise ValueError(f"translation_law: expected 'gaussian' or 'sphere' but got {translation_law!r}")
    image_pairs(n_images, pairs)  # validates `pairs`
    K = camera_matrix(K)
    if K.ndim != 2:
        raise ValueError(f"K: expected one (3, 3) intrinsic matrix but got shape {K.shape}")
    if motion not in MOTIONS:
        raise ValueError(f"motion: expected one of {list(MOTIONS)} but got {motion!r}")
    departure = float(departure)
    if not (np.isfinite(departure) and departure >= 0):
        raise ValueError(f"departure: expected a non-negative angle (radians) but got {departure!r}")
    if motion == "general" and departure != 0:
        raise ValueError(
            f"departure: expected 0 for motion 'general' (no family to depart from) but got {departure!r}"
        )

    if motion == "general":
        axis, angle, t = _motion_draws(
            n_images, seed, experiment, lo, hi, translation_scale, translation_law, first_trial, stop
        )
        R = rotation_from_axis_angle(axis, angle)
    else:
        if translation_law != "gaussian":
            raise ValueError(
                f"translation_law: expected 'gaussian' for motion {motion!r} (the families fix"
                f" their own translations) but got {translation_law!r}"
            )
        R, t = family_motion_draws(
            motion, n_images, seed, experiment, lo, hi, translation_scale, first_trial, stop
        )
        R, t = depart_motions(R, t, departure, seed, experiment, first_trial, stop)
    settings = {
        "n_images": n_images,
        "trials": trials,
        "first_trial": first_trial,
        "seed": int(seed),
        "experiment": experiment,
        "K": K.tolist(),
        "a": a if isinstance(a, str) else np.asarray(a, dtype=float).tolist(),
        "d": d if isinstance(d, str) else np.asarray(d, dtype=float).tolist(),
        "angle_range": [lo, hi],
        "translation_scale": float(translation_scale),
        "translation_law": translation_law,
        "pairs": pairs,
    }
    if motion != "general":
        settings["motion"] = motion
        settings["departure"] = departure
    return simulation_from_motion(
        K,
        R,
        t,
        a=_draw_plane(a, "a", seed, experiment, first_trial, stop, (3,)),
        d=_draw_plane(d, "d", seed, experiment, first_trial, stop, ()),
        pairs=pairs,
        seed=int(seed),
        settings=settings,
    )


def perturb_scales(
    s: Any,
    level: float,
    *,
    seed: int,
    experiment: str,
    law: Literal["std", "variance"] = "std",
    stream: str = "scale-noise",
    first_trial: int = 0,
) -> NDArray[np.float64]:
    """Scales with zero-mean Gaussian noise relative to their true values (section 4 (2)).

    ``s_noisy = s (1 + sigma z)`` with ``z`` standard normal per trial and pair, and
    ``sigma = level`` (``law="std"``: "a variance of 10 %" read as a standard deviation of 10 %
    of the true value) or ``sigma = sqrt(level)`` (``law="variance"``: read literally). The same
    ``z`` serve every level (common random numbers), so curves over the level are smooth.

    Parameters
    ----------
    s : array_like (trials, m)
        True scales.
    level : float >= 0
        Noise level as a fraction of the true value (0.1 for the paper's 10 %).
    first_trial : int
        Trial index of the first row of ``s`` (chunked runs).

    An object array ``s`` of mpmath or python-flint ``arb`` numbers (the high-precision tier)
    is perturbed by the same draws ``z`` and ``level``, taken as exact, in its own arithmetic.
    """
    s = as_array(s, "s", (None, None))
    level = float(level)
    if not (np.isfinite(level) and level >= 0):
        raise ValueError(f"level: expected a non-negative noise level but got {level!r}")
    if law not in ("std", "variance"):
        raise ValueError(f"law: expected 'std' or 'variance' but got {law!r}")
    trials, m = s.shape
    return _perturbed(s, level, law, scale_noise_draws(seed, experiment, stream, m, first_trial, trials))


def scale_noise_draws(
    seed: int, experiment: str, stream: str, m: int, first_trial: int, trials: int
) -> NDArray[np.float64]:
    """The standard normal draws z (trials, m) of :func:`perturb_scales`: one stream per scale
    k, keyed by (seed, experiment, stream, k, trial)."""
    return np.stack(
        [
            trial_draws(seed, experiment, stream, k, (), first_trial, first_trial + trials)
            for k in range(m)
        ],
        axis=-1,
    )


def _perturbed(s: NDArray[Any], level: float, law: str, z: NDArray[np.float64]) -> NDArray[Any]:
    """``s (1 + sigma z)`` of :func:`perturb_scales` for validated ``s``, ``level`` and ``law``
    and its draws ``z`` (:func:`scale_noise_draws`)."""
    sigma = level if law == "std" else np.sqrt(level)
    if s.dtype == object:
        one = s.flat[0] * 0 + 1
        sigma = one * level if law == "std" else _object_sqrt(one * level)
        return s * (1 + sigma * z.astype(object))
    return s * (1 + sigma * z)
