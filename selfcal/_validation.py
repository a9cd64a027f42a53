"""Input checks shared by the public functions: every failure is a ``ValueError`` whose message
names what was expected and what came."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

EPS = float(np.finfo(np.float64).eps)


def _shape_text(trailing: tuple[int | None, ...]) -> str:
    return "(..., " + ", ".join("m" if d is None else str(d) for d in trailing) + ")"


def as_array(
    value: Any,
    name: str,
    trailing: tuple[int | None, ...],
    *,
    allow_object: bool = True,
    min_ndim: int | None = None,
) -> NDArray[Any]:
    """``value`` as a float64 array (object arrays pass through when allowed), checked to end in
    ``trailing`` (``None`` matches any size) and, for float data, to be finite."""
    array = np.asarray(value)
    if array.dtype.kind == "c":
        raise ValueError(f"{name}: expected real numbers but got dtype {array.dtype}")
    if array.dtype == object:
        if not allow_object:
            raise ValueError(f"{name}: expected a float64 array but got an object array")
    elif array.dtype.kind in "biuf":
        array = array.astype(np.float64, copy=False)
    else:
        raise ValueError(f"{name}: expected a real numeric array but got dtype {array.dtype}")
    need = len(trailing) if min_ndim is None else min_ndim
    if array.ndim < need or any(
        want is not None and got != want
        for want, got in zip(trailing, array.shape[array.ndim - len(trailing) :], strict=True)
    ):
        raise ValueError(
            f"{name}: expected shape {_shape_text(trailing)} but got shape {array.shape}"
        )
    if array.dtype != object and not np.all(np.isfinite(array)):
        bad = first_index(~np.isfinite(array))
        raise ValueError(f"{name}: expected finite values but got {array[bad]} at index {bad}")
    return array


def positive_int(value: Any, name: str, minimum: int) -> int:
    """An integer at least ``minimum``, or a ``ValueError`` naming what came."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name}: expected an integer >= {minimum} but got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: expected an integer >= {minimum} but got {value}")
    return int(value)


def first_index(mask: NDArray[np.bool_]) -> tuple[int, ...]:
    """Index of the first true entry of ``mask``."""
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _at(mask: NDArray[np.bool_]) -> str:
    """' at batch index (i, ...)' for the first true entry of a batch mask, '' without batch."""
    return f" at batch index {first_index(mask)}" if mask.ndim else ""


def camera_matrix(K: Any) -> NDArray[Any]:
    """An intrinsic matrix (..., 3, 3): upper triangular, K33 != 0, K11 K22 != 0.

    Returned scaled so that K33 = 1 (K is homogeneous).
    """
    K = as_array(K, "K", (3, 3))
    lower = np.stack([K[..., 1, 0], K[..., 2, 0], K[..., 2, 1]], axis=-1)
    bad = np.any(lower != 0, axis=-1)
    if np.any(bad):
        where = first_index(bad) if bad.ndim else ()
        raise ValueError(
            "K: expected an upper-triangular intrinsic matrix but got (K21, K31, K32) = "
            f"{tuple(lower[where].tolist())}{_at(bad)}"
        )
    bad = K[..., 2, 2] == 0
    if np.any(bad):
        raise ValueError(
            f"K: expected K33 != 0 (K33 is the homogeneous scale) but got K33 = 0{_at(bad)}"
        )
    K = K / K[..., 2:3, 2:3]
    bad = K[..., 0, 0] * K[..., 1, 1] == 0
    if np.any(bad):
        where = first_index(bad) if bad.ndim else ()
        raise ValueError(
            "K: expected nonzero focal lengths K11 and K22 but got "
            f"K11 = {K[where][0, 0]}, K22 = {K[where][1, 1]}{_at(bad)}"
        )
    return K


def distinct_names(values: Any, name: str, allowed: Any) -> tuple[str, ...]:
    """A non-empty tuple of distinct names from ``allowed``, or a ``ValueError`` naming what came."""
    if isinstance(values, str) or not isinstance(values, Sequence) or not values:
        raise ValueError(
            f"{name}: expected a non-empty sequence from {list(allowed)} but got {values!r}"
        )
    for value in values:
        if value not in allowed:
            raise ValueError(f"{name}: expected names from {list(allowed)} but got {value!r}")
    if len(set(values)) != len(values):
        raise ValueError(f"{name}: expected distinct names but got {list(values)}")
    return tuple(values)
