"""Half-vectorisation in the appendix's order (the one convention for the unknowns)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal._validation import as_array

__all__ = ["vech", "unvech", "VECH3_INDEX", "VECH4_INDEX"]

#: (row, col), 0-based, of ``vech`` for 3x3: (11, 12, 13, 22, 23, 33).
VECH3_INDEX: tuple[tuple[int, int], ...] = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
#: (row, col), 0-based, of ``vech`` for 4x4: the 3x3 part, then (14, 24, 34, 44).
VECH4_INDEX: tuple[tuple[int, int], ...] = VECH3_INDEX + ((0, 3), (1, 3), (2, 3), (3, 3))

_INDEX = {3: VECH3_INDEX, 4: VECH4_INDEX}
_SIZE = {6: 3, 10: 4}


def vech(M: Any) -> NDArray[Any]:
    """Half-vectorise symmetric matrices in the appendix's order.

    Parameters
    ----------
    M : array_like, shape (..., 3, 3) or (..., 4, 4)
        Symmetric matrices (only the upper triangle is read).

    Returns
    -------
    ndarray, shape (..., 6) or (..., 10)
        For 3x3, ``x = (c11, c12, c13, c22, c23, c33)`` (the paper's ``x = (c1, ..., c6)``,
        section 2.1.2); for 4x4, ``y = (O11, O12, O13, O22, O23, O33, O14, O24, O34, O44)``,
        the order of the appendix's matrix B (section 2.2, eq. (4)).
    """
    M = as_array(M, "M", (None, None))
    n = M.shape[-1]
    if M.shape[-2] != n or n not in _INDEX:
        raise ValueError(f"M: expected shape (..., 3, 3) or (..., 4, 4) but got shape {M.shape}")
    rows, cols = zip(*_INDEX[n], strict=True)
    return M[..., list(rows), list(cols)]


def unvech(v: Any) -> NDArray[Any]:
    """Inverse of :func:`vech`: (..., 6) -> (..., 3, 3) and (..., 10) -> (..., 4, 4), symmetric."""
    v = as_array(v, "v", (None,))
    m = v.shape[-1]
    if m not in _SIZE:
        raise ValueError(f"v: expected shape (..., 6) or (..., 10) but got shape {v.shape}")
    n = _SIZE[m]
    M = np.empty(v.shape[:-1] + (n, n), dtype=v.dtype)
    for k, (i, j) in enumerate(_INDEX[n]):
        M[..., i, j] = v[..., k]
        M[..., j, i] = v[..., k]
    return M
