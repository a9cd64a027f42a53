"""The coefficient blocks and stacked matrices A(s) and B(s') of the paper (appendix)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal import _generated as gen
from selfcal._validation import EPS, as_array, first_index

__all__ = ["kruppa_blocks", "quadric_blocks", "kruppa_matrix", "quadric_matrix"]

#: A pair's block ``L(F) - s R(e)`` whose largest entry is below this fraction of the size of
#: its two terms (``max|F|^2 + |s| max|e|^2``, the size of the entries of L and of s R) is the
#: block of a pure translation: then F is skew-symmetric, ``F C F^T = s [e]_x C [e]_x^T`` for
#: every C and the block vanishes identically, so what is left is the rounding of F and e'
#: (measured up to ~6e3 eps for focal lengths 50..5000 with far-off principal points). Below
#: sqrt(eps) more than half the digits have cancelled and the rows carry no equation; a rotation
#: by theta leaves a block of relative size ~ theta * |K|, so only rotations below ~1e-11 rad
#: are caught.
PURE_TRANSLATION_TOL = float(np.sqrt(EPS))


def _broadcast_pair(L: NDArray[Any], R: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any]]:
    if L.shape == R.shape:
        return L, R
    shape = np.broadcast_shapes(L.shape, R.shape)
    return np.broadcast_to(L, shape).copy(), np.broadcast_to(R, shape).copy()


def kruppa_blocks(F: Any, e: Any) -> tuple[NDArray[Any], NDArray[Any]]:
    """The Kruppa coefficient blocks of one image pair (appendix, ``L^k`` and ``R^k`` of A).

    Parameters
    ----------
    F : array_like, shape (..., 3, 3)
        Fundamental matrices, image 1 to image k.
    e : array_like, shape (..., 3)
        Epipoles ``e'_k`` in image k. Leading axes of ``F`` and ``e`` broadcast.

    Returns
    -------
    L, R : ndarray, shape (..., 6, 6)
        ``L x = vech(F C F^T)`` and ``R x = vech([e]_x C [e]_x^T)`` for ``x = vech(C)`` (order
        c11, c12, c13, c22, c23, c33; rows in the same order), so eq. (1) reads
        ``(L - s R) x = 0``. Float64 for numeric input; object arrays stay object arrays.
    """
    F = as_array(F, "F", (3, 3))
    e = as_array(e, "e", (3,))
    return _broadcast_pair(gen.kruppa_L(F), gen.kruppa_R(e))


def quadric_blocks(P: Any) -> tuple[NDArray[Any], NDArray[Any]]:
    """The dual-quadric coefficient blocks of one camera (appendix, ``L^k`` and ``R^k`` of B).

    Parameters
    ----------
    P : array_like, shape (..., 3, 4)
        Projective cameras, in the frame where camera 1 is ``[I | 0]``.

    Returns
    -------
    L, R : ndarray, shape (..., 6, 10)
        ``L = [I_6 | 0]`` (``L y = vech(C)``, C the upper-left block of Omega*) and
        ``R y = vech(P Omega* P^T)`` for ``y = vech(Omega*)`` in the order
        (O11, O12, O13, O22, O23, O33, O14, O24, O34, O44), so eq. (3) reads
        ``(L - s' R) y = 0``.
    """
    P = as_array(P, "P", (3, 4))
    return gen.quadric_L(P), gen.quadric_R(P)


def _scales(s: Any, batch: tuple[int, ...], name: str) -> NDArray[Any]:
    s = as_array(s, name, (None,), min_ndim=1)
    try:
        np.broadcast_shapes(s.shape, batch)
    except ValueError:
        raise ValueError(
            f"{name}: expected one scale per pair, shape broadcastable to {batch}, but got shape"
            f" {s.shape}"
        ) from None
    return s


def _stack(blocks: NDArray[Any]) -> NDArray[Any]:
    """(..., m, 6, c) -> (..., 6m, c): block k occupies rows 6(k-1) .. 6k-1."""
    *batch, m, rows, cols = blocks.shape
    return blocks.reshape(*batch, m * rows, cols)


def kruppa_matrix(F: Any, e: Any, s: Any) -> NDArray[Any]:
    """The Kruppa coefficient matrix ``A(s)`` (paper eq. (2) and appendix), not normalised.

    Parameters
    ----------
    F : array_like, shape (..., m, 3, 3)
        One fundamental matrix per image pair (pairs (1, k) in the paper).
    e : array_like, shape (..., m, 3)
        The matching epipoles.
    s : array_like, shape (..., m)
        The Kruppa scales ``s_k`` (exact: ``1 / det(K)^2``).

    Returns
    -------
    A : ndarray, shape (..., 6m, 6)
        Rows ``6(k-1) .. 6k-1`` are ``L^k - s_k R^k``; ``A(s) vech(K K^T) = 0`` at the true s.

    Raises
    ------
    ValueError
        On a shape mismatch, non-finite values, a pair whose F vanishes (zero translation: its
        six rows would be zero), or a pair whose block ``L - s R`` vanishes identically at the
        given scale (pure translation, see :data:`PURE_TRANSLATION_TOL`).
    """
    F = as_array(F, "F", (None, 3, 3))
    e = as_array(e, "e", (None, 3))
    if F.shape[-3] != e.shape[-2]:
        raise ValueError(
            f"e: expected one epipole per fundamental matrix (m = {F.shape[-3]}) but got"
            f" m = {e.shape[-2]}"
        )
    batch = np.broadcast_shapes(F.shape[:-2], e.shape[:-1])
    s = _scales(s, batch, "s")
    if F.dtype != object:
        zero = np.all(F == 0, axis=(-2, -1))
        if np.any(zero):
            raise ValueError(
                f"F: expected nonzero fundamental matrices but F = 0 at index {first_index(zero)}"
                " (a zero translation, or a pure rotation): that pair's Kruppa rows are degenerate"
            )
    blocks = gen.kruppa_block(F, e, s)
    if blocks.dtype == object:
        vanish = np.all((blocks == 0).astype(bool), axis=(-2, -1))
    else:
        size = np.abs(F).max(axis=(-2, -1)) ** 2 + np.abs(s) * np.abs(e).max(axis=-1) ** 2
        vanish = np.abs(blocks).max(axis=(-2, -1)) <= PURE_TRANSLATION_TOL * size
    if np.any(vanish):
        raise ValueError(
            "F, e, s: expected pairs whose Kruppa block L(F) - s R(e) is not identically zero but"
            f" it vanishes at index {first_index(vanish)} (max |L - s R| <= sqrt(eps) *"
            " (max|F|^2 + |s| max|e|^2)): a pure translation (R = I, F skew-symmetric) satisfies"
            " the Kruppa equations for every C, so that pair carries no constraint"
        )
    return _stack(blocks)


def quadric_matrix(P: Any, s: Any) -> NDArray[Any]:
    """The dual-quadric coefficient matrix ``B(s')`` (paper eq. (4) and appendix).

    Parameters
    ----------
    P : array_like, shape (..., m, 3, 4)
        Projective cameras 2..n, in the frame where camera 1 is ``[I | 0]`` (camera 1's own
        equation is ``L y - L y = 0`` at s' = 1 and carries no information).
    s : array_like, shape (..., m)
        The scales ``s'_k`` (exact: 1 for H of section 3.3).

    Returns
    -------
    B : ndarray, shape (..., 6m, 10)
        Rows ``6(k-1) .. 6k-1`` are ``L - s'_k R(P_k)``; ``B(1) vech(Omega*) = 0``.
    """
    P = as_array(P, "P", (None, 3, 4))
    s = _scales(s, P.shape[:-2], "s")
    return _stack(gen.quadric_block(P, s))
