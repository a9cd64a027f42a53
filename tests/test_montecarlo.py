"""selfcal.monte_carlo: bitwise equal to the reference pipeline (NumPy backend), within the
conditioning of it (the fused C chain), independent of chunks, threads and how a run is split
(both backends); keys, settings, progress; bad input and degenerate geometry."""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from selfcal import (
    CONDITION_KINDS,
    condition_number,
    kruppa_matrix,
    monte_carlo,
    perturb_scales,
    quadric_matrix,
    row_normalize,
    simulate,
)
from selfcal._io import dumps_json
from selfcal._montecarlo import (
    DEFAULT_CHUNK_TRIALS,
    FAMILY_PARAMETERS,
    METHODS,
    MOTION_PARAMETERS,
    monte_carlo_noise_levels,
)
from selfcal._simulate import image_pairs
from tests.strategies import LEDGER, intrinsics, planes

KINDS = tuple(CONDITION_KINDS)
SEEDS = st.integers(0, 2**32 - 1)
BACKENDS = st.sampled_from(["c", "numpy"])
EPS = float(np.finfo(np.float64).eps)
#: The fused chain and the reference pipeline compute each singular value of the same
#: coefficient matrix to within sqrt(m n) eps sigma_1 of the exact value (m x n matrices;
#: tests/test_fused.py derives and checks it against mpmath), and their row normalisations
#: differ by at most sqrt(n) (n / 2 + 3) eps sigma_1 in 2-norm. So every singular value of the
#: two differs by at most delta sigma_1, delta the sum, and the reciprocal of a condition number
#: sigma_k / sigma_1 by at most 2 delta / (1 - delta) (Weyl), whatever the conditioning: a
#: plain condition number at rounding level agrees as 1 / cond, an effective one of 1e6 to a
#: relative 1e6 delta.
NORMALISATION_EPS = 3.0


def _reciprocal_tolerance(rows: int, cols: int, normalize: bool) -> float:
    delta = 2 * np.sqrt(rows * cols) * EPS
    if normalize:
        delta += np.sqrt(cols) * (cols / 2 + NORMALISATION_EPS) * EPS
    return 2 * delta / (1 - delta)


def reference(
    n_images: int,
    trials: int,
    seed: int,
    *,
    experiment: str = "monte_carlo",
    scale_noise: float = 0.0,
    noise_law: str = "std",
    normalize: bool = True,
    first_trial: int = 0,
    **motion: Any,
) -> dict[str, np.ndarray]:
    """What monte_carlo computes, with the public functions one step at a time."""
    sim = simulate(n_images, trials, seed, experiment=experiment, first_trial=first_trial, **motion)
    s, sq = sim.s, sim.s_quadric
    if scale_noise > 0:
        kw: dict[str, Any] = dict(
            seed=seed, experiment=experiment, law=noise_law, first_trial=first_trial
        )
        s, sq = perturb_scales(s, scale_noise, **kw), perturb_scales(sq, scale_noise, **kw)
    A, B = kruppa_matrix(sim.F, sim.e, s), quadric_matrix(sim.P, sq)
    if normalize:
        A, B = row_normalize(A), row_normalize(B)
    return {
        f"{name}_{kind}": condition_number(M, kind)  # type: ignore[arg-type]
        for name, M in (("kruppa", A), ("quadric", B))
        for kind in KINDS
    }


@st.composite
def settings(draw: st.DrawFn) -> dict[str, Any]:
    """Every option monte_carlo passes on, in general position."""
    out: dict[str, Any] = {
        "pairs": draw(st.sampled_from(["first", "all"])),
        "translation_law": draw(st.sampled_from(["gaussian", "sphere"])),
        "translation_scale": draw(st.floats(0.01, 100.0)),
        "normalize": draw(st.booleans()),
        "scale_noise": draw(st.sampled_from([0.0, 0.01, 0.1])),
        "noise_law": draw(st.sampled_from(["std", "variance"])),
        "experiment": draw(st.sampled_from(["monte_carlo", "another experiment"])),
    }
    if draw(st.booleans()):
        out["K"] = draw(intrinsics())
    plane = draw(st.sampled_from(["paper", "random", "drawn"]))
    if plane == "random":
        out["a"], out["d"] = "random", "random"
    elif plane == "drawn":
        out["a"], out["d"] = draw(planes())
    return out


def _pipeline_runs(test: Any) -> Any:
    """The runs both backends are checked on against the reference pipeline: any image count,
    trial count, seed, first trial and settings, with the smallest run and one that straddles
    a random block (BLOCK_TRIALS = 1024) and a chunk boundary pinned."""
    test = example(n_images=6, trials=40, seed=1, first_trial=1010, options={"pairs": "all"})(test)
    test = example(n_images=3, trials=1, seed=0, first_trial=0, options={})(test)
    return given(
        n_images=st.integers(3, 6),
        trials=st.integers(1, 40),
        seed=SEEDS,
        first_trial=st.integers(0, 3000),
        options=settings(),
    )(test)


@_pipeline_runs
def test_matches_reference_pipeline_bitwise(
    n_images: int, trials: int, seed: int, first_trial: int, options: dict[str, Any]
) -> None:
    got = monte_carlo(
        n_images,
        trials,
        seed,
        first_trial=first_trial,
        kinds=KINDS,
        chunk_trials=16,
        backend="numpy",
        **options,
    )
    want = reference(n_images, trials, seed, first_trial=first_trial, **options)
    assert set(got) == set(want) | {"seed", "settings"}
    for key, value in want.items():
        assert got[key].dtype == np.float64 and got[key].shape == (trials,), key
        np.testing.assert_array_equal(got[key], value, err_msg=key)


@_pipeline_runs
def test_fused_chain_matches_reference_pipeline_to_its_conditioning(
    n_images: int, trials: int, seed: int, first_trial: int, options: dict[str, Any]
) -> None:
    got = monte_carlo(
        n_images, trials, seed, first_trial=first_trial, kinds=KINDS, chunk_trials=16,
        backend="c", **options,
    )
    want = reference(n_images, trials, seed, first_trial=first_trial, **options)
    assert got["settings"]["backend"] == "c"
    pairs = len(image_pairs(n_images, options.get("pairs", "first")))
    normalize = options.get("normalize", True)
    for key, value in want.items():
        method, kind = key.split("_")
        rows = 6 * (pairs if method == "kruppa" else n_images - 1)
        cols = (6 if method == "kruppa" else 10) - (kind == "dehomogenised")
        tol = _reciprocal_tolerance(rows, cols, normalize)
        assert got[key].dtype == np.float64 and got[key].shape == (trials,), key
        assert np.all(np.isfinite(got[key])) and np.all(got[key] >= 1.0), key
        difference = np.abs(1.0 / got[key] - 1.0 / value)
        LEDGER.record("monte_carlo: |1/cond_c - 1/cond_numpy| / tolerance", difference, tol)
        assert np.all(difference <= tol), key


@given(
    n_images=st.integers(3, 5),
    trials=st.integers(1, 300),
    chunk_trials=st.integers(1, 400),
    workers=st.integers(1, 3),
    seed=SEEDS,
    backend=BACKENDS,
)
@example(n_images=3, trials=300, chunk_trials=7, workers=3, seed=5, backend="c")
@example(n_images=3, trials=300, chunk_trials=7, workers=3, seed=5, backend="numpy")
def test_results_do_not_depend_on_chunks_or_workers(
    n_images: int, trials: int, chunk_trials: int, workers: int, seed: int, backend: str
) -> None:
    one = monte_carlo(
        n_images, trials, seed, workers=1, chunk_trials=DEFAULT_CHUNK_TRIALS, backend=backend
    )
    other = monte_carlo(
        n_images, trials, seed, workers=workers, chunk_trials=chunk_trials, backend=backend
    )
    assert dumps_json(_jsonable(one)) == dumps_json(_jsonable(other))


@given(head=st.integers(1, 200), tail=st.integers(1, 200), seed=SEEDS, n_images=st.integers(3, 4))
def test_first_trial_splits_a_run(head: int, tail: int, seed: int, n_images: int) -> None:
    whole = monte_carlo(n_images, head + tail, seed, scale_noise=0.1, chunk_trials=64)
    first = monte_carlo(n_images, head, seed, scale_noise=0.1)
    second = monte_carlo(n_images, tail, seed, scale_noise=0.1, first_trial=head)
    for key in whole:
        if key in ("seed", "settings"):
            continue
        np.testing.assert_array_equal(whole[key], np.concatenate([first[key], second[key]]))
    assert second["settings"]["first_trial"] == head


def _jsonable(result: dict[str, Any]) -> dict[str, Any]:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in result.items()}


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_same_seed_gives_identical_json_and_another_seed_does_not(backend: str) -> None:
    kw: dict[str, Any] = dict(scale_noise=0.1, kinds=KINDS, backend=backend)
    first = dumps_json(_jsonable(monte_carlo(4, 50, 11, **kw)))
    again = dumps_json(_jsonable(monte_carlo(4, 50, 11, **kw)))
    other = dumps_json(_jsonable(monte_carlo(4, 50, 12, **kw)))
    assert first == again
    assert first != other  # control: the seed does reach the numbers
    assert '"seed": 11' in first and f'"backend": "{backend}"' in first


def test_the_backend_reaches_the_numbers() -> None:
    # control of the agreement test: the two backends are two computations (their plain
    # condition numbers, ratios of rounding noise, differ)
    c = monte_carlo(3, 50, 4, backend="c")
    numpy_ = monte_carlo(3, 50, 4, backend="numpy")
    assert not np.array_equal(c["quadric_plain"], numpy_["quadric_plain"])
    assert c["settings"] == {**numpy_["settings"], "backend": "c"}


def test_keys_shapes_and_settings() -> None:
    result = monte_carlo(
        3, 7, 3, methods=("quadric",), kinds=("effective",), angle_range=(0.1, 1.0),
        backend="numpy",
    )
    assert set(result) == {"quadric_effective", "seed", "settings"}
    assert result["quadric_effective"].shape == (7,)
    assert result["seed"] == 3
    assert result["settings"] == {
        "n_images": 3,
        "trials": 7,
        "first_trial": 0,
        "experiment": "monte_carlo",
        "scale_noise": 0.0,
        "noise_law": "std",
        "normalize": True,
        "kinds": ["effective"],
        "methods": ["quadric"],
        "backend": "numpy",
        "angle_range": (0.1, 1.0),
    }
    default = monte_carlo(3, 2, 3)
    assert set(default) == {f"{m}_{k}" for m in METHODS for k in ("plain", "effective")} | {
        "seed",
        "settings",
    }


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_one_method_gives_the_same_numbers_as_both(backend: str) -> None:
    both = monte_carlo(4, 30, 9, kinds=KINDS, backend=backend)
    for method in METHODS:
        alone = monte_carlo(4, 30, 9, kinds=KINDS, methods=(method,), backend=backend)
        for kind in KINDS:
            np.testing.assert_array_equal(alone[f"{method}_{kind}"], both[f"{method}_{kind}"])


@given(n_images=st.integers(3, 6), seed=SEEDS)
def test_effective_never_exceeds_plain_and_both_are_at_least_one(n_images: int, seed: int) -> None:
    # sigma_(c-1) >= sigma_c: a swapped key or a wrong singular-value index breaks this
    result = monte_carlo(n_images, 20, seed, scale_noise=0.1)
    for method in METHODS:
        plain, effective = result[f"{method}_plain"], result[f"{method}_effective"]
        assert np.all(effective <= plain)
        assert np.all(effective >= 1.0)
        assert np.all(np.isfinite(effective))


def test_exact_scales_leave_plain_at_rounding_level_and_effective_not() -> None:
    # exact scales: A(s) and B(1) have a null vector, so sigma_min is rounding noise
    # (plain ~ 1/eps) while effective stays moderate; with noisy scales plain drops (control)
    exact = monte_carlo(3, 200, 2)
    noisy = monte_carlo(3, 200, 2, scale_noise=0.1)
    for method in METHODS:
        assert np.median(exact[f"{method}_plain"]) > 1e3 * np.median(exact[f"{method}_effective"])
        assert np.median(noisy[f"{method}_plain"]) < 1e-3 * np.median(exact[f"{method}_plain"])


def test_progress_reports_every_chunk_in_order() -> None:
    calls: list[tuple[int, int]] = []
    monte_carlo(3, 250, 1, chunk_trials=100, workers=2, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(100, 250), (200, 250), (250, 250)]


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_a_pure_translation_is_reported_not_passed_on(backend: str) -> None:
    # angle 0: F is skew-symmetric and the Kruppa block vanishes; the error must come out of
    # the worker threads, naming the cause
    with pytest.raises(ValueError, match="pure translation"):
        monte_carlo(
            3, 300, 1, angle_range=(0.0, 0.0), chunk_trials=50, workers=2, backend=backend
        )
    # control: the quadric side alone has no such degeneracy, and small angles are fine
    assert np.all(
        np.isfinite(
            monte_carlo(3, 5, 1, angle_range=(0.0, 0.0), methods=("quadric",))["quadric_effective"]
        )
    )
    assert np.all(np.isfinite(monte_carlo(3, 5, 1, angle_range=(0.1, 0.2))["kruppa_effective"]))


def test_motion_parameters_are_those_of_simulate() -> None:
    # a parameter added to simulate must be implemented by the fast path before it is accepted
    keyword = {
        name
        for name, p in inspect.signature(simulate).parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    }
    assert set(MOTION_PARAMETERS) == keyword - {"experiment", "first_trial"} - set(
        FAMILY_PARAMETERS
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_images": 2}, "n_images: expected an integer >= 3"),
        ({"trials": 0}, "trials: expected an integer >= 1"),
        ({"trials": 2.5}, "trials: expected an integer"),
        ({"seed": -1}, "seed: expected a non-negative integer"),
        ({"chunk_trials": 0}, "chunk_trials: expected an integer >= 1"),
        ({"workers": 0}, "workers: expected an integer >= 1"),
        ({"first_trial": -1}, "first_trial: expected an integer >= 0"),
        ({"kinds": ("bogus",)}, "kinds: expected names from"),
        ({"kinds": "plain"}, "kinds: expected a non-empty sequence"),
        ({"kinds": ()}, "kinds: expected a non-empty sequence"),
        ({"kinds": ("plain", "plain")}, "kinds: expected distinct names"),
        ({"methods": ("dlt",)}, "methods: expected names from"),
        ({"scale_noise": -0.1}, "scale_noise: expected a non-negative level"),
        ({"scale_noise": float("nan")}, "scale_noise: expected a non-negative level"),
        ({"scale_noise": "0.1"}, "scale_noise: expected a non-negative level"),
        ({"noise_law": "sigma"}, "noise_law: expected 'std' or 'variance'"),
        ({"angle": (0, 1)}, r"motion: expected keyword arguments from .* but got \['angle'\]"),
        ({"angle_range": (2.0, 1.0)}, "angle_range: expected 0 <= low <= high"),
        ({"pairs": "some"}, "pairs: expected 'first' or 'all'"),
        ({"progress": 3}, "progress: expected a callable"),
        ({"backend": "fortran"}, r"backend: expected one of \['auto', 'c', 'numpy'\]"),
    ],
)
def test_bad_arguments_raise_value_error_naming_them(kwargs: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {"n_images": 3, "trials": 4, "seed": 1}
    args.update(kwargs)
    n_images, trials, seed = args.pop("n_images"), args.pop("trials"), args.pop("seed")
    with pytest.raises(ValueError, match=match):
        monte_carlo(n_images, trials, seed, **args)


NOISE_LEVELS = st.lists(
    st.tuples(st.sampled_from([0.0, 0.1, 0.25, 1.5]), st.sampled_from(["std", "variance"])),
    min_size=1, max_size=4,
)


@given(
    n_images=st.integers(3, 5), trials=st.integers(1, 1500), seed=SEEDS, levels=NOISE_LEVELS,
    backend=BACKENDS, motion=st.sampled_from([{}, {"pairs": "all"}, {"a": "random", "d": "random"}]),
)
@example(n_images=5, trials=1500, seed=3, levels=[(0.1, "std"), (0.25, "variance"), (0.0, "std")],
         backend="c", motion={"pairs": "all"})
def test_noise_levels_are_the_runs_of_each_level_bit_for_bit(
    n_images: int, trials: int, seed: int, levels: list[tuple[float, str]], backend: str,
    motion: dict[str, Any],
) -> None:
    """The levels share the chunks' motions and draws of the relative errors: each is the run
    at its own level, the same bits and settings (more than one chunk in the example)."""
    runs = monte_carlo_noise_levels(n_images, trials, seed, levels, kinds=KINDS, backend=backend, **motion)
    assert len(runs) == len(levels)
    for (level, law), got in zip(levels, runs, strict=True):
        want = monte_carlo(
            n_images, trials, seed, scale_noise=level, noise_law=law, kinds=KINDS, backend=backend, **motion
        )
        assert dumps_json(_jsonable(got)) == dumps_json(_jsonable(want))


@pytest.mark.parametrize(
    ("levels", "match"),
    [
        ([], r"levels: expected a non-empty sequence"),
        ("std", r"levels: expected a non-empty sequence"),
        ([0.1], r"levels: expected \(scale_noise, noise_law\) pairs"),
        ([(0.1, "std", 1)], r"levels: expected \(scale_noise, noise_law\) pairs"),
        ([(-0.1, "std")], "scale_noise: expected a non-negative level"),
        ([(0.1, "sigma")], "noise_law: expected 'std' or 'variance'"),
    ],
)
def test_bad_noise_levels_raise_value_error_naming_them(levels: Any, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        monte_carlo_noise_levels(3, 4, 1, levels)
