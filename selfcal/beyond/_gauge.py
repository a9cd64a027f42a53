"""Gauge study: how the paper's condition numbers change under choices that leave the geometry
(the cameras, the images, K) unchanged.

Gauges (each a family of options; the first option is the paper's choice):

* ``unit``: the unit of translation, ``t -> lambda t`` (remark 1; section 3.3 gives no unit).
* ``frame_ad``: the projective frame through ``H = [[K^-1, 0], [a^T, d]]`` (footnote 2).
* ``frame_H``: any invertible 4x4 ``G`` (``P_k -> P_k G``), then back to camera 1 = [I | 0]
  (:func:`selfcal.images._reconstruct.canonicalize`, without rescaling): s' stays 1.
* ``image``: image coordinates ``x -> T x`` (pixels; Pollefeys' ``K_N^-1``; Hartley's
  isotropic scaling about the centre; the ideal ``K^-1``): ``F -> T^-T F T^-1``, ``e' -> T e'``,
  ``s -> s / det(T)^2``, ``P_k -> T P_k diag(T^-1, 1)``, s' unchanged.
* ``vech``: the unknowns as plain entries (the paper) or with sqrt 2 on the off-diagonal ones
  (which makes the vectorisation an isometry): the columns of A and B divided by the weights.

Every matrix is row-normalised (remark 3) after the change, then its condition number taken.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._linalg import CONDITION_KINDS, condition_number, row_normalize
from selfcal._matrices import kruppa_matrix, quadric_matrix
from selfcal._random import trial_draws
from selfcal._simulate import (
    PAPER_A,
    PAPER_D,
    PAPER_K,
    perturb_scales,
    simulate,
    simulation_from_motion,
)
from selfcal._validation import EPS
from selfcal.audit._intervals import changes_hands, share_record
from selfcal.images._reconstruct import canonicalize, normalizing_intrinsics

__all__ = [
    "GAUGES",
    "UNITS",
    "GAUGE_TOL_FACTOR",
    "gauge_data",
    "matrices_in_gauge",
    "invariance_table",
    "IMAGE_SIZE",
]

#: Translation units tried (lambda in t -> lambda t): six decades around the paper's.
UNITS = (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1e3)

#: Image size for the normalising transforms (the paper's principal point is its centre).
IMAGE_SIZE = (1024, 768)

#: A measure is invariant under a gauge when every trial's condition number changes by at most
#: ``GAUGE_TOL_FACTOR * eps * kappa`` relative: the computed sigma_min of a row-normalised
#: r x c matrix carries an absolute error of ~ max(r, c) eps sigma_1, i.e. a relative error of
#: ~ 18 eps kappa here, and the change of gauge rounds the data once more (a few operations per
#: entry); 1e3 covers both with margin, far below any change a gauge could make on purpose.
GAUGE_TOL_FACTOR = 1e3

#: Random options per random gauge family.
RANDOM_OPTIONS = 3

#: The relative scale-factor noise of the perturbed setting (the paper's 10% level of section 4).
SCALE_NOISE = 0.1

_D6 = np.array([1.0, np.sqrt(2), np.sqrt(2), 1.0, np.sqrt(2), 1.0])
_D10 = np.concatenate([_D6, [np.sqrt(2), np.sqrt(2), np.sqrt(2), 1.0]])


def _image_transforms(K: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    w, h = IMAGE_SIZE
    hartley = np.array([[np.sqrt(2) * 2 / w, 0, -np.sqrt(2)], [0, np.sqrt(2) * 2 / w, -np.sqrt(2) * h / w], [0, 0, 1.0]])
    return {
        "pixels": np.eye(3),
        "pollefeys": np.linalg.inv(normalizing_intrinsics(w, h)),
        "hartley": hartley,
        "ideal_K^-1": np.linalg.inv(K),
    }


def _gauge_options(seed: int, trials: int) -> dict[str, list[tuple[str, Any]]]:
    key = "beyond-gauge"
    ad: list[tuple[str, Any]] = [("paper", (PAPER_A, PAPER_D)), ("a=0,d=1", (np.zeros(3), 1.0))]
    for r in range(RANDOM_OPTIONS):
        a = trial_draws(seed, key, f"frame-a-{r}", 0, (3,), 0, trials)
        z = trial_draws(seed, key, f"frame-d-{r}", 0, (), 0, trials)
        u = trial_draws(seed, key, f"frame-d-sign-{r}", 0, (), 0, trials, "uniform")
        ad.append((f"random {r + 1}", (a, np.where(u < 0.5, -1.0, 1.0) * np.exp(z))))
    H: list[tuple[str, Any]] = [("identity", None)]
    for r in range(RANDOM_OPTIONS):
        H.append((f"random {r + 1}", trial_draws(seed, key, f"frame-H-{r}", 0, (4, 4), 0, trials)))
    return {
        "unit": [(f"{u:g}", u) for u in (1.0,) + tuple(v for v in UNITS if v != 1.0)],
        "frame_ad": ad,
        "frame_H": H,
        "image": list(_image_transforms(PAPER_K).items()),
        "vech": [("plain", False), ("sqrt2", True)],
    }


#: The gauge families, in table order.
GAUGES = ("unit", "frame_ad", "frame_H", "image", "vech")


def matrices_in_gauge(sim: Any, gauge: str, option: Any, s: Any = None, s_quadric: Any = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Row-normalised ``A(s)`` and ``B(s')`` of a simulation after one gauge change.

    Parameters
    ----------
    sim : Simulation
        The paper's setting (pairs (1, k), H of section 3.3).
    gauge : one of :data:`GAUGES`
    option : the option's value (see :func:`gauge_data`)
    s, s_quadric : array_like, optional
        Scales to use instead of the exact ones (perturbed scales); they are transformed with
        the data where the gauge changes them (``image``: s / det(T)^2).
    """
    s = sim.s if s is None else np.asarray(s, dtype=float)
    sq = sim.s_quadric if s_quadric is None else np.asarray(s_quadric, dtype=float)
    F, e, P = sim.F, sim.e, sim.P
    if gauge == "unit":
        lam = float(option)
        other = simulation_from_motion(sim.K, sim.R, lam * sim.t, a=PAPER_A, d=PAPER_D)
        F, e, P = other.F, other.e, other.P
    elif gauge == "frame_ad":
        a, d = option
        other = simulation_from_motion(sim.K, sim.R, sim.t, a=a, d=d)
        P = other.P
    elif gauge == "frame_H":
        if option is not None:
            first = np.broadcast_to(np.eye(3, 4), P.shape[:-3] + (1, 3, 4))
            allcams = np.concatenate([first, P], axis=-3) @ np.asarray(option)[:, None]
            P = canonicalize(allcams, normalize=False)[:, 1:]
    elif gauge == "image":
        T = np.asarray(option, dtype=float)
        Tinv = np.linalg.inv(T)
        F = Tinv.T @ F @ Tinv
        e = (T @ e[..., None])[..., 0]
        s = s / np.linalg.det(T) ** 2
        G = np.eye(4)
        G[:3, :3] = Tinv
        P = T @ P @ G
    elif gauge != "vech":
        raise ValueError(f"gauge: expected one of {GAUGES} but got {gauge!r}")
    A = kruppa_matrix(F, e, s)
    B = quadric_matrix(P, sq)
    if gauge == "vech" and option:
        A = A / _D6
        B = B / _D10
    return row_normalize(A), row_normalize(B)


def gauge_data(trials: int, seed: int) -> dict[str, Any]:
    """Condition numbers of every measure under every gauge option, per trial.

    The measures: (method, kind, scales) for the two methods, the three kinds of
    :data:`selfcal.CONDITION_KINDS` and the exact or 10%-perturbed scales (the plain kind with
    exact scales is left out: its sigma_min is 0 in exact arithmetic, so it is rounding noise).

    Returns
    -------
    dict
        ``values[gauge][option][measure]`` -> ndarray (trials,), ``options[gauge]`` -> option
        names, ``measures`` -> measure names (``"<method>/<kind>/<scales>"``), ``settings``.
    """
    sim = simulate(3, trials, seed, experiment="beyond-gauge")
    kw = dict(seed=seed, experiment="beyond-gauge")
    s_noisy = perturb_scales(sim.s, SCALE_NOISE, **kw)  # type: ignore[arg-type]
    sq_noisy = perturb_scales(sim.s_quadric, SCALE_NOISE, **kw)  # type: ignore[arg-type]
    options = _gauge_options(seed, trials)
    measures = [
        f"{method}/{kind}/{scales}"
        for method in ("kruppa", "quadric")
        for kind in CONDITION_KINDS
        for scales in ("exact", "perturbed")
        if not (kind == "plain" and scales == "exact")
    ]
    values: dict[str, dict[str, dict[str, NDArray[np.float64]]]] = {}
    for gauge in GAUGES:
        values[gauge] = {}
        for name, option in options[gauge]:
            out: dict[str, NDArray[np.float64]] = {}
            for scales, (s, sq) in (("exact", (None, None)), ("perturbed", (s_noisy, sq_noisy))):
                A, B = matrices_in_gauge(sim, gauge, option, s, sq)
                for kind in CONDITION_KINDS:
                    if kind == "plain" and scales == "exact":
                        continue
                    out[f"kruppa/{kind}/{scales}"] = condition_number(A, kind)  # type: ignore[arg-type]
                    out[f"quadric/{kind}/{scales}"] = condition_number(B, kind)  # type: ignore[arg-type]
            values[gauge][name] = out
    return {
        "values": values,
        "options": {g: [name for name, _ in options[g]] for g in GAUGES},
        "measures": measures,
        "settings": {
            "trials": trials,
            "seed": int(seed),
            "experiment": "beyond-gauge",
            "n_images": 3,
            "units": list(UNITS),
            "scale_noise": SCALE_NOISE,
            "random_options": RANDOM_OPTIONS,
            "image_size": list(IMAGE_SIZE),
            "tolerance": f"{GAUGE_TOL_FACTOR:g} eps kappa",
        },
    }


def invariance_table(data: dict[str, Any]) -> dict[str, Any]:
    """Per measure and gauge: invariant or not, and the range of the per-trial fold change.

    Returns
    -------
    dict
        ``cells[measure][gauge]`` = ``{"invariant": bool, "fold_min": float, "fold_max": float,
        "median_fold_min": float, "median_fold_max": float}`` (fold = value / value at the
        paper's option; the median over trials, its min and max over the options), and
        ``share[kind/scales][gauge]`` = ``{"min", "max", "trials", "count_by_option",
        "by_option", "interval_by_option", "side_by_option", "flips"}``: the share of trials
        with cond(B) > cond(A) over the gauge's options, with Wilson intervals; flips = two
        options whose intervals lie on opposite sides of 1/2.
    """
    values = data["values"]
    cells: dict[str, dict[str, Any]] = {}
    for measure in data["measures"]:
        cells[measure] = {}
        for gauge in GAUGES:
            opts = data["options"][gauge]
            ref = values[gauge][opts[0]][measure]
            worst = 0.0
            folds, medians = [], []
            for name in opts:
                v = values[gauge][name][measure]
                fold = v / ref
                rel = np.abs(fold - 1) / (GAUGE_TOL_FACTOR * EPS * np.maximum(ref, 1.0))
                worst = max(worst, float(np.max(rel)))
                folds.append(fold)
                medians.append(float(np.median(fold)))
            f = np.concatenate(folds)
            cells[measure][gauge] = {
                "invariant": worst <= 1.0,
                "fold_min": float(np.min(f)),
                "fold_max": float(np.max(f)),
                "median_fold_min": min(medians),
                "median_fold_max": max(medians),
            }
    share: dict[str, dict[str, Any]] = {}
    for kind in CONDITION_KINDS:
        for scales in ("exact", "perturbed"):
            if kind == "plain" and scales == "exact":
                continue
            key = f"{kind}/{scales}"
            share[key] = {}
            for gauge in GAUGES:
                larger = [
                    values[gauge][n][f"quadric/{key}"] > values[gauge][n][f"kruppa/{key}"]
                    for n in data["options"][gauge]
                ]
                shares = [float(np.mean(b)) for b in larger]
                # a change of side needs two options whose Wilson intervals lie on opposite
                # sides of 1/2 (a tie is neither side)
                records = [share_record(int(np.sum(b)), int(b.size)) for b in larger]
                sides = [r["side"] for r in records]
                share[key][gauge] = {
                    "min": min(shares),
                    "max": max(shares),
                    "trials": int(larger[0].size),
                    "count_by_option": dict(
                        zip(data["options"][gauge], [int(np.sum(b)) for b in larger], strict=True)
                    ),
                    "by_option": dict(zip(data["options"][gauge], shares, strict=True)),
                    "interval_by_option": dict(
                        zip(data["options"][gauge], [r["interval"] for r in records], strict=True)
                    ),
                    "side_by_option": dict(zip(data["options"][gauge], sides, strict=True)),
                    "flips": changes_hands(sides),
                }
    return {"cells": cells, "share": share}
