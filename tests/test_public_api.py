"""The public face: the names each public namespace exports, and the moved top-level names."""

from __future__ import annotations

import importlib
import warnings

import pytest

import selfcal

#: What each public namespace exports. A change here is a change of the public API.
PUBLIC_NAMES: dict[str, set[str]] = {
    "selfcal": {
        "CONDITION_KINDS", "PAPER_A", "PAPER_D", "PAPER_K", "Simulation", "calibrate_kruppa",
        "ImageCalibration", "calibrate_images",
        "calibrate_quadric", "condition_number", "image_pairs", "intrinsics_from_conic",
        "kruppa_blocks", "kruppa_matrix", "merge_monte_carlo", "monte_carlo", "perturb_scales",
        "quadric_blocks", "quadric_matrix", "row_normalize", "run_sweep", "simulate",
        "simulation_from_motion", "singular_values", "split_monte_carlo", "unvech", "vech",
    },
    "selfcal.geometry": {
        "cross_matrix", "dual_quadric_from_homography", "epipole_from_motion",
        "fundamental_from_motion", "homography_from_plane", "kruppa_scale_from_intrinsics",
        "projective_cameras_from_motion", "rotation_from_axis_angle",
    },
    "selfcal.exact": {
        "PAPER_A_EXACT", "PAPER_D_EXACT", "PAPER_K_EXACT", "is_zero_exact", "null_space_exact",
        "proportional_exact", "rank_exact", "rationals_from_numbers", "rotation_from_cayley",
        "simulation_from_rationals", "CRITICAL_METHODS", "criticality_exact",
        "exact_family_motion", "rank3_solutions_exact", "simulation_from_family_exact",
    },
    "selfcal.precise": {
        "LADDER_DIGITS", "ConditionEnclosure", "OrderingCounts", "certify_order",
        "condition_enclosure", "condition_enclosures", "condition_number_precise",
        "condition_numbers_precise", "confirm_monte_carlo", "confirm_orderings",
        "confirm_summaries", "gram_eigenvalue_enclosures", "json_from_confirmation",
        "monte_carlo_certified", "monte_carlo_precise", "monte_carlo_screened",
        "plot_precision_ladder",
        "precision_ladder", "simulate_certified", "simulate_precise", "singular_values_precise",
        "summary_enclosure", "working_precision",
    },
    "selfcal.audit": {
        "CLAIM_IDS", "PAPER", "AuditConfig", "Finding", "config_from_args", "run_audit",
        "run_claims", "write_report",
    },
    "selfcal.beyond": {"SIZES", "run_beyond"},
    "selfcal.images": {
        "IMAGE_METHODS", "BundleAdjustment", "ImageCalibration", "LinearResult", "bundle_adjust",
        "calibrate_images", "epipole_from_fundamental", "fundamental_from_points",
        "intrinsics_error", "kruppa_linear", "normalizing_intrinsics", "projective_reconstruction",
        "quadric_linear", "refine_kruppa", "refine_quadric",
    },
    "selfcal.datasets": {
        "NAMES", "Dataset", "Tracks", "fundamental_from_cameras", "krt_from_cameras", "load",
        "load_images", "names", "reprojection_errors", "sampson_errors", "tracks_from_images",
        "tracks_from_matches", "triangulate_tracks",
    },
    "selfcal.kernels": {
        "kruppa_L", "kruppa_R", "kruppa_block", "quadric_L", "quadric_R", "quadric_block",
    },
    "selfcal.testing": {
        "BLOCK_TOL_FACTOR", "CALIBRATE_FACTOR", "DECOMPOSE_FACTOR", "FOCAL_FACTOR",
        "FUNDAMENTAL_FACTOR", "KRUPPA_PROPERTY", "METHODS", "ORDERS_3", "ORDERS_4",
        "QUADRIC_PROPERTY", "CheckResult", "ConformanceError", "Convention", "EntryMismatch",
        "ShapeMismatch", "check_calibration", "check_focal_from_fundamental", "check_fundamental",
        "check_kruppa_blocks", "check_quadric_blocks", "conventions_for", "exact_value",
        "focals_reference", "hypothesis_settings", "kruppa_blocks_reference",
        "quadric_blocks_reference", "strategies",
    },
}


@pytest.mark.parametrize("namespace", sorted(PUBLIC_NAMES))
def test_namespace_exports_exactly_its_public_names(namespace: str) -> None:
    module = importlib.import_module(namespace)
    assert set(module.__all__) == PUBLIC_NAMES[namespace]
    assert len(module.__all__) == len(set(module.__all__)), "a name is listed twice"
    missing = [name for name in module.__all__ if not hasattr(module, name)]
    assert not missing, f"{namespace}.__all__ lists names it does not define: {missing}"


def test_top_level_stays_small() -> None:
    assert len(selfcal.__all__) <= 30


@pytest.mark.parametrize("namespace", sorted(set(PUBLIC_NAMES) - {"selfcal"}))
def test_subpackage_is_reachable_as_an_attribute(namespace: str) -> None:
    sub = namespace.split(".", 1)[1]
    assert getattr(selfcal, sub) is importlib.import_module(namespace)


@pytest.mark.parametrize("name, home", sorted(selfcal._MOVED.items()))
def test_moved_name_warns_and_resolves_to_its_new_home(name: str, home: str) -> None:
    with pytest.warns(DeprecationWarning, match=f"{home}.{name}"):
        value = getattr(selfcal, name)
    assert value is getattr(importlib.import_module(home), name)


def test_core_names_do_not_warn() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in selfcal.__all__:
            getattr(selfcal, name)


def test_unknown_attribute_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        selfcal.no_such_name  # noqa: B018
