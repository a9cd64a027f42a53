"""Whether two runs of the audit agree as far as floating point lets them: on one machine byte
for byte, across machines in what a reader can rely on.

Two machines of one kind round differently where their BLAS kernels differ (another kernel
for another CPU, another thread count, the fused chain's SIMD width): every double computed
through a LAPACK factorisation may move in its last digits, and a quantity at the rounding
level (a ``plain`` condition number, whose smallest singular value is rounding) moves by any
amount. So across machines two ``claims.json`` agree when

* every verdict and decision is the same string;
* every count and flag is the same, except inside a rounding-level subtree (:data:`ROUNDING_KEYS`:
  the ``plain`` kind, as a key or as the ``kind`` of a record, and the trial lists of
  comparisons the certified tier found undecided or flipped), which the report marks as
  rounding noise and no verdict reads;
* every other number agrees to :data:`REPORT_REL_TOL` relative, except numbers at the
  rounding level of a condition number (:data:`ROUNDING_CONDITION`) and numbers that measure
  rounding itself (:data:`ROUNDING_MEASURES`);
* the findings whose trials end in iterative stopping rules (:data:`STOPPING_RULE_FINDINGS`)
  agree in their verdicts and decisions.

Free text is not compared (its numbers are the data's, compared where they are stored).
:func:`machine_fingerprint` names what decides the rounding; it is written with the report,
and two reports of one fingerprint must be identical.
"""

from __future__ import annotations

import importlib
import math
import platform
import sys
from typing import Any

import numpy as np

from selfcal._validation import EPS

__all__ = [
    "REPORT_REL_TOL",
    "ROUNDING_MEASURES",
    "STOPPING_RULE_FINDINGS",
    "ROUNDING_CONDITION",
    "ROUNDING_KEYS",
    "OWN_BLAS_MODULES",
    "VERDICT_KEYS",
    "disagreements",
    "machine_fingerprint",
]

#: Modules that load a BLAS of their own when first imported (SciPy's, and OpenCV's wheels
#: ship an OpenBLAS too): a stage that runs in the audit's process imports them, one on the
#: pool does not, so the fingerprint imports them before it lists the loaded BLAS libraries.
OWN_BLAS_MODULES = ("scipy.linalg", "cv2")

#: Keys whose string values are judgements and must be equal on every machine.
VERDICT_KEYS = frozenset({"verdict", "decision", "c14_verdict", "status"})

#: Subtrees that hold rounding noise by construction: the ``plain`` condition number
#: (sigma_max / sigma_min of an exactly singular matrix, whose sigma_min is rounding) and the
#: trials the certified recomputation could not decide or found flipped (at the rounding
#: level of their comparison by definition). No verdict is decided inside them.
ROUNDING_KEYS = frozenset({"plain", "undecided_items", "flipped_items", "machine"})

#: Keys whose numbers measure rounding itself (a relative change of an exact invariant, the
#: error of an exact identity in floating point, a residual, a float32 difference, an error
#: over its rounding bound, the precision ladder's digits): their digits are rounding, only
#: the decision made from them (below the bound, an invariant) must agree, and that is a
#: verdict.
ROUNDING_MEASURES = (
    "relative_change", "over_bound", "max_error", "residual", "sigma1", "sigma4", "float32",
    "rel_difference", "rel_error", "relative_error", "log10",
)

#: Findings whose trials end in iterative stopping rules (the end-to-end study's refinements,
#: B1, B2 and B5; the bundle adjustments of B7): a trial at the edge of a rule's tolerance or
#: cap converges on one machine and not on another (measured: 1 of the 40 trials of a cell, 1
#: or 2 of 200 bundle draws), which moves the cell's counts and medians. Their verdicts and
#: decisions must agree; their counts and statistics are compared on one machine only.
STOPPING_RULE_FINDINGS = frozenset({"B1", "B2", "B5", "B7"})

#: Numbers elsewhere agree to this relative difference across machines: they are computed
#: through factorisations with condition numbers up to ~1e8 (effective condition numbers of
#: the study's captures), so rounding leaves them ~1e8 * eps ~ 2e-8 apart; measured between the
#: NumPy and the fused C backend: at most 1.2e-7. 1e-6 leaves a factor 8.
REPORT_REL_TOL = 1e-6

#: A number at least this large is a condition number at the rounding level (its smallest
#: singular value ~ 64 eps of the largest): it measures rounding, which moves by any amount.
ROUNDING_CONDITION = 1.0 / (64 * EPS)


def machine_fingerprint() -> dict[str, Any]:
    """What decides the rounding of the audit's numbers on this machine: the Python and NumPy
    versions, the processor's architecture and the SIMD features NumPy dispatches on, the BLAS
    libraries (name, version, kernel architecture, threading layer) of every library the audit
    computes with (:data:`OWN_BLAS_MODULES` loaded first: the same list whichever stages ran in
    this process)."""
    from threadpoolctl import threadpool_info

    for module in OWN_BLAS_MODULES:
        try:
            importlib.import_module(module)
        except ImportError:  # an optional library that is not installed computes nothing
            pass

    blas = sorted(
        (
            {
                "api": str(info.get("internal_api")),
                "version": str(info.get("version")),
                "architecture": str(info.get("architecture")),
                "threading": str(info.get("threading_layer")),
            }
            for info in threadpool_info()
            if info.get("user_api") == "blas"
        ),
        key=lambda d: (d["api"], d["version"]),
    )
    from numpy._core._multiarray_umath import __cpu_features__

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        # NumPy's own SIMD loops (exp, log, sums) dispatch on these at run time
        "cpu_features": sorted(name for name, on in __cpu_features__.items() if on),
        "blas": blas,
        "byteorder": sys.byteorder,
    }


def _close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    if max(abs(a), abs(b)) >= ROUNDING_CONDITION:
        return True
    return abs(a - b) <= REPORT_REL_TOL * max(abs(a), abs(b))


def _parts(key: Any) -> set[str]:
    return set(str(key).replace("/", "_").split("_"))


def _verdicts_only(a: Any, b: Any, path: str) -> list[str]:
    """Compare only the verdict and decision strings of two subtrees."""
    out: list[str] = []
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) & set(b)):
            here = f"{path}.{key}"
            if key in VERDICT_KEYS and isinstance(a[key], str):
                if a[key] != b[key]:
                    out.append(f"{here}: {a[key]!r} != {b[key]!r}")
            else:
                out += _verdicts_only(a[key], b[key], here)
    elif isinstance(a, list) and isinstance(b, list):
        for k, (u, v) in enumerate(zip(a, b, strict=False)):
            out += _verdicts_only(u, v, f"{path}[{k}]")
    return out


def disagreements(a: Any, b: Any, path: str = "") -> list[str]:
    """Where two audit reports (parsed ``claims.json``) disagree across machines (see the
    module docstring): a list of ``"path: a != b"``, empty when they agree."""
    out: list[str] = []
    if isinstance(a, dict) and isinstance(b, dict):
        if a.get("kind") in ROUNDING_KEYS and a.get("kind") == b.get("kind"):
            return []  # a record of the plain kind
        if a.get("id") in STOPPING_RULE_FINDINGS and a.get("id") == b.get("id"):
            return _verdicts_only(a, b, path)
        if set(a) != set(b):
            return [f"{path}: keys {sorted(set(a) ^ set(b))} in one report only"]
        for key in sorted(a):
            parts = _parts(key)
            if key in ROUNDING_KEYS or ROUNDING_KEYS & parts:
                continue
            here = f"{path}.{key}" if path else key
            if key in VERDICT_KEYS:
                if a[key] != b[key]:
                    out.append(f"{here}: {a[key]!r} != {b[key]!r}")
                continue
            if any(m in str(key) for m in ROUNDING_MEASURES):
                continue
            out += disagreements(a[key], b[key], here)
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} != {len(b)} items"]
        for k, (u, v) in enumerate(zip(a, b, strict=True)):
            out += disagreements(u, v, f"{path}[{k}]")
        return out
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, int) and isinstance(b, int):
        return [] if a == b else [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, int | float) and isinstance(b, int | float):
        return [] if _close(float(a), float(b)) else [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, str) and isinstance(b, str):
        return []
    if a is None or b is None:
        return [] if a is None and b is None else [f"{path}: {a!r} != {b!r}"]
    return [] if type(a) is type(b) else [f"{path}: {type(a).__name__} != {type(b).__name__}"]
