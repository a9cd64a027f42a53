"""Benchmark (b): the per-trial NumPy loop a user would write without selfcal.

One trial at a time: Rodrigues' formula, ``F = K^-T [t]_x R K^-1``, ``e' = K t``,
``P = K [R | t] H``, the coefficient blocks from Kronecker products
(``vec(F C F^T) = (F kron F) vec(C)``, then the duplication / elimination matrices of vech),
row normalisation and ``np.linalg.svd(compute_uv=False)``. It is built independently of
selfcal's generated kernels (standard vech order; the singular values do not depend on the
order of rows or columns), so agreement with selfcal is also a cross-check of the kernels.

It takes the same random inputs as selfcal (axes, angles, translations of the same trials), so
both do the same work on the same trials.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def _vech_matrices(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Duplication D (vec(S) = D vech(S)) and elimination E (vech(S) = E vec(S)), row-major."""
    pairs = [(i, j) for i in range(n) for j in range(i, n)]
    D = np.zeros((n * n, len(pairs)))
    E = np.zeros((len(pairs), n * n))
    for k, (i, j) in enumerate(pairs):
        D[i * n + j, k] = 1.0
        D[j * n + i, k] = 1.0
        E[k, i * n + j] = 1.0
    return D, E


D3, E3 = _vech_matrices(3)
D4, _ = _vech_matrices(4)
#: vech of the upper-left 3x3 block of a symmetric 4x4 (the quadric's L = [I_6 | 0] up to order)
L4 = np.zeros((6, 10))
for _k, (_i, _j) in enumerate((i, j) for i in range(3) for j in range(i, 3)):
    L4[_k, [(a, b) for a in range(4) for b in range(a, 4)].index((_i, _j))] = 1.0


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rodrigues(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    u = axis / np.linalg.norm(axis)
    U = _skew(u)
    return np.cos(angle) * np.eye(3) + np.sin(angle) * U + (1 - np.cos(angle)) * np.outer(u, u)


def _cond(M: NDArray[np.float64]) -> tuple[float, float]:
    M = M / np.linalg.norm(M, axis=1, keepdims=True)
    sv = np.linalg.svd(M, compute_uv=False)
    return sv[0] / sv[-1], sv[0] / sv[M.shape[1] - 2]


def plain_loop(
    axes: NDArray[np.float64],
    angles: NDArray[np.float64],
    translations: NDArray[np.float64],
    K: NDArray[np.float64],
    a: NDArray[np.float64],
    d: float,
    methods: tuple[str, ...] = ("kruppa", "quadric"),
) -> dict[str, Any]:
    """Plain and effective condition numbers per trial, one trial at a time.

    ``axes`` (T, n-1, 3), ``angles`` (T, n-1), ``translations`` (T, n-1, 3): the motions of
    images 2..n relative to image 1, as :func:`selfcal.simulate` draws them.
    """
    trials, m = angles.shape
    out = {
        f"{method}_{kind}": np.empty(trials)
        for method in methods
        for kind in ("plain", "effective")
    }
    # what does not change from trial to trial is computed once (as a careful user would)
    Kinv = np.linalg.inv(K)
    s = 1.0 / np.linalg.det(K) ** 2
    H = np.zeros((4, 4))
    H[:3, :3] = Kinv
    H[3, :3] = a
    H[3, 3] = d
    for i in range(trials):
        A_rows, B_rows = [], []
        for k in range(m):
            R = _rodrigues(axes[i, k], angles[i, k])
            t = translations[i, k]
            if "kruppa" in methods:
                F = Kinv.T @ _skew(t) @ R @ Kinv
                ex = _skew(K @ t)
                A_rows.append(E3 @ np.kron(F, F) @ D3 - s * (E3 @ np.kron(ex, ex) @ D3))
            if "quadric" in methods:
                P = K @ np.column_stack([R, t]) @ H
                B_rows.append(L4 - E3 @ np.kron(P, P) @ D4)
        if "kruppa" in methods:
            out["kruppa_plain"][i], out["kruppa_effective"][i] = _cond(np.vstack(A_rows))
        if "quadric" in methods:
            out["quadric_plain"][i], out["quadric_effective"][i] = _cond(np.vstack(B_rows))
    return out
