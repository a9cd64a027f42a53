# GENERATED FILE -- DO NOT EDIT.
# Source: symbolic/derivation.py (SymPy derivation of the coefficient families),
# printed by symbolic/codegen.py. Regenerate with `python -m symbolic.codegen`;
# `python -m symbolic.codegen --check` fails when this file drifts from the derivation.

"""Batched coefficient kernels of selfcal, generated from the SymPy derivation.

Each kernel takes arrays with leading batch axes that broadcast against each other and
returns the coefficient matrices with those leading axes. float64 in, float64 out; object
arrays (mpmath, SymPy, python-flint numbers) in, object arrays out, computed exactly as the
numbers' own arithmetic does.
"""

import numpy as np


def _operand(value, trailing, name):
    """Array view of an argument; float64 unless it holds Python objects."""
    array = np.asarray(value)
    if array.dtype != object:
        array = array.astype(np.float64, copy=False)
    if array.ndim < len(trailing) or tuple(array.shape[array.ndim - len(trailing):]) != trailing:
        raise ValueError(
            f"{name}: expected an array of shape (..., {', '.join(map(str, trailing))})"
            f" but got shape {array.shape}"
        )
    return array


def _output(shape, operands):
    """An output array filled with a zero of the operands' element type, and that type's one."""
    if any(op.dtype == object for op in operands):
        zero = 0
        for op in operands:
            if op.dtype == object and op.size:
                zero = op.flat[0] * 0
                break
        return np.full(shape, zero, dtype=object), zero + 1
    return np.zeros(shape, dtype=np.float64), 1.0


def _component(array, index):
    """One entry of every matrix of a batch, as a contiguous array (fast elementwise loops)."""
    return array[(Ellipsis,) + index].copy()


def _batch_last(out):
    """(rows, cols, ...) -> C-contiguous (..., rows, cols).

    Entries are computed into a component-major array, so each entry is one contiguous write;
    one transposing copy then gives the usual layout. Values are those of writing each entry
    in place: the layout changes no arithmetic.
    """
    return np.moveaxis(out, (0, 1), (-2, -1)).copy()

__all__ = ['kruppa_L', 'kruppa_R', 'kruppa_block', 'quadric_L', 'quadric_R', 'quadric_block']


def kruppa_L(F):
    """vech(F C F^T) = L(F) vech(C).

    Arguments F (..., 3, 3); leading axes broadcast. Returns (..., 6, 6).
    """
    F = _operand(F, (3, 3), 'F')
    batch = np.broadcast_shapes(F.shape[:F.ndim - 2])
    out, one = _output((6, 6) + batch, (F,))
    F11 = _component(F, (0, 0))
    F12 = _component(F, (0, 1))
    F13 = _component(F, (0, 2))
    F21 = _component(F, (1, 0))
    F22 = _component(F, (1, 1))
    F23 = _component(F, (1, 2))
    F31 = _component(F, (2, 0))
    F32 = _component(F, (2, 1))
    F33 = _component(F, (2, 2))
    out[0, 0] = F11**2
    out[0, 1] = 2*F11*F12
    out[0, 2] = 2*F11*F13
    out[0, 3] = F12**2
    out[0, 4] = 2*F12*F13
    out[0, 5] = F13**2
    out[1, 0] = F11*F21
    out[1, 1] = F11*F22 + F12*F21
    out[1, 2] = F11*F23 + F13*F21
    out[1, 3] = F12*F22
    out[1, 4] = F12*F23 + F13*F22
    out[1, 5] = F13*F23
    out[2, 0] = F11*F31
    out[2, 1] = F11*F32 + F12*F31
    out[2, 2] = F11*F33 + F13*F31
    out[2, 3] = F12*F32
    out[2, 4] = F12*F33 + F13*F32
    out[2, 5] = F13*F33
    out[3, 0] = F21**2
    out[3, 1] = 2*F21*F22
    out[3, 2] = 2*F21*F23
    out[3, 3] = F22**2
    out[3, 4] = 2*F22*F23
    out[3, 5] = F23**2
    out[4, 0] = F21*F31
    out[4, 1] = F21*F32 + F22*F31
    out[4, 2] = F21*F33 + F23*F31
    out[4, 3] = F22*F32
    out[4, 4] = F22*F33 + F23*F32
    out[4, 5] = F23*F33
    out[5, 0] = F31**2
    out[5, 1] = 2*F31*F32
    out[5, 2] = 2*F31*F33
    out[5, 3] = F32**2
    out[5, 4] = 2*F32*F33
    out[5, 5] = F33**2
    return _batch_last(out)


def kruppa_R(e):
    """vech([e]_x C [e]_x^T) = R(e) vech(C).

    Arguments e (..., 3); leading axes broadcast. Returns (..., 6, 6).
    """
    e = _operand(e, (3,), 'e')
    batch = np.broadcast_shapes(e.shape[:e.ndim - 1])
    out, one = _output((6, 6) + batch, (e,))
    e1 = _component(e, (0,))
    e2 = _component(e, (1,))
    e3 = _component(e, (2,))
    out[0, 3] = e3**2
    out[0, 4] = -2*e2*e3
    out[0, 5] = e2**2
    out[1, 1] = -e3**2
    out[1, 2] = e2*e3
    out[1, 4] = e1*e3
    out[1, 5] = -e1*e2
    out[2, 1] = e2*e3
    out[2, 2] = -e2**2
    out[2, 3] = -e1*e3
    out[2, 4] = e1*e2
    out[3, 0] = e3**2
    out[3, 2] = -2*e1*e3
    out[3, 5] = e1**2
    out[4, 0] = -e2*e3
    out[4, 1] = e1*e3
    out[4, 2] = e1*e2
    out[4, 4] = -e1**2
    out[5, 0] = e2**2
    out[5, 1] = -2*e1*e2
    out[5, 3] = e1**2
    return _batch_last(out)


def kruppa_block(F, e, s):
    """L(F) - s R(e), one pair's 6 rows of A(s) (paper eq. (2), appendix).

    Arguments F (..., 3, 3), e (..., 3), s (...); leading axes broadcast. Returns (..., 6, 6).
    """
    F = _operand(F, (3, 3), 'F')
    e = _operand(e, (3,), 'e')
    s = _operand(s, (), 's')
    batch = np.broadcast_shapes(F.shape[:F.ndim - 2], e.shape[:e.ndim - 1], s.shape)
    out, one = _output((6, 6) + batch, (F, e, s,))
    F11 = _component(F, (0, 0))
    F12 = _component(F, (0, 1))
    F13 = _component(F, (0, 2))
    F21 = _component(F, (1, 0))
    F22 = _component(F, (1, 1))
    F23 = _component(F, (1, 2))
    F31 = _component(F, (2, 0))
    F32 = _component(F, (2, 1))
    F33 = _component(F, (2, 2))
    e1 = _component(e, (0,))
    e2 = _component(e, (1,))
    e3 = _component(e, (2,))
    out[0, 0] = F11**2
    out[0, 1] = 2*F11*F12
    out[0, 2] = 2*F11*F13
    out[0, 3] = F12**2 - e3**2*s
    out[0, 4] = 2*F12*F13 + 2*e2*e3*s
    out[0, 5] = F13**2 - e2**2*s
    out[1, 0] = F11*F21
    out[1, 1] = F11*F22 + F12*F21 + e3**2*s
    out[1, 2] = F11*F23 + F13*F21 - e2*e3*s
    out[1, 3] = F12*F22
    out[1, 4] = F12*F23 + F13*F22 - e1*e3*s
    out[1, 5] = F13*F23 + e1*e2*s
    out[2, 0] = F11*F31
    out[2, 1] = F11*F32 + F12*F31 - e2*e3*s
    out[2, 2] = F11*F33 + F13*F31 + e2**2*s
    out[2, 3] = F12*F32 + e1*e3*s
    out[2, 4] = F12*F33 + F13*F32 - e1*e2*s
    out[2, 5] = F13*F33
    out[3, 0] = F21**2 - e3**2*s
    out[3, 1] = 2*F21*F22
    out[3, 2] = 2*F21*F23 + 2*e1*e3*s
    out[3, 3] = F22**2
    out[3, 4] = 2*F22*F23
    out[3, 5] = F23**2 - e1**2*s
    out[4, 0] = F21*F31 + e2*e3*s
    out[4, 1] = F21*F32 + F22*F31 - e1*e3*s
    out[4, 2] = F21*F33 + F23*F31 - e1*e2*s
    out[4, 3] = F22*F32
    out[4, 4] = F22*F33 + F23*F32 + e1**2*s
    out[4, 5] = F23*F33
    out[5, 0] = F31**2 - e2**2*s
    out[5, 1] = 2*F31*F32 + 2*e1*e2*s
    out[5, 2] = 2*F31*F33
    out[5, 3] = F32**2 - e1**2*s
    out[5, 4] = 2*F32*F33
    out[5, 5] = F33**2
    return _batch_last(out)


def quadric_L(P):
    """vech(Omega[:3, :3]) = L vech(Omega).

    Arguments P (..., 3, 4); leading axes broadcast. Returns (..., 6, 10).
    """
    P = _operand(P, (3, 4), 'P')
    batch = np.broadcast_shapes(P.shape[:P.ndim - 2])
    out, one = _output((6, 10) + batch, (P,))
    out[0, 0] = one
    out[1, 1] = one
    out[2, 2] = one
    out[3, 3] = one
    out[4, 4] = one
    out[5, 5] = one
    return _batch_last(out)


def quadric_R(P):
    """vech(P Omega P^T) = R(P) vech(Omega).

    Arguments P (..., 3, 4); leading axes broadcast. Returns (..., 6, 10).
    """
    P = _operand(P, (3, 4), 'P')
    batch = np.broadcast_shapes(P.shape[:P.ndim - 2])
    out, one = _output((6, 10) + batch, (P,))
    P11 = _component(P, (0, 0))
    P12 = _component(P, (0, 1))
    P13 = _component(P, (0, 2))
    P14 = _component(P, (0, 3))
    P21 = _component(P, (1, 0))
    P22 = _component(P, (1, 1))
    P23 = _component(P, (1, 2))
    P24 = _component(P, (1, 3))
    P31 = _component(P, (2, 0))
    P32 = _component(P, (2, 1))
    P33 = _component(P, (2, 2))
    P34 = _component(P, (2, 3))
    out[0, 0] = P11**2
    out[0, 1] = 2*P11*P12
    out[0, 2] = 2*P11*P13
    out[0, 3] = P12**2
    out[0, 4] = 2*P12*P13
    out[0, 5] = P13**2
    out[0, 6] = 2*P11*P14
    out[0, 7] = 2*P12*P14
    out[0, 8] = 2*P13*P14
    out[0, 9] = P14**2
    out[1, 0] = P11*P21
    out[1, 1] = P11*P22 + P12*P21
    out[1, 2] = P11*P23 + P13*P21
    out[1, 3] = P12*P22
    out[1, 4] = P12*P23 + P13*P22
    out[1, 5] = P13*P23
    out[1, 6] = P11*P24 + P14*P21
    out[1, 7] = P12*P24 + P14*P22
    out[1, 8] = P13*P24 + P14*P23
    out[1, 9] = P14*P24
    out[2, 0] = P11*P31
    out[2, 1] = P11*P32 + P12*P31
    out[2, 2] = P11*P33 + P13*P31
    out[2, 3] = P12*P32
    out[2, 4] = P12*P33 + P13*P32
    out[2, 5] = P13*P33
    out[2, 6] = P11*P34 + P14*P31
    out[2, 7] = P12*P34 + P14*P32
    out[2, 8] = P13*P34 + P14*P33
    out[2, 9] = P14*P34
    out[3, 0] = P21**2
    out[3, 1] = 2*P21*P22
    out[3, 2] = 2*P21*P23
    out[3, 3] = P22**2
    out[3, 4] = 2*P22*P23
    out[3, 5] = P23**2
    out[3, 6] = 2*P21*P24
    out[3, 7] = 2*P22*P24
    out[3, 8] = 2*P23*P24
    out[3, 9] = P24**2
    out[4, 0] = P21*P31
    out[4, 1] = P21*P32 + P22*P31
    out[4, 2] = P21*P33 + P23*P31
    out[4, 3] = P22*P32
    out[4, 4] = P22*P33 + P23*P32
    out[4, 5] = P23*P33
    out[4, 6] = P21*P34 + P24*P31
    out[4, 7] = P22*P34 + P24*P32
    out[4, 8] = P23*P34 + P24*P33
    out[4, 9] = P24*P34
    out[5, 0] = P31**2
    out[5, 1] = 2*P31*P32
    out[5, 2] = 2*P31*P33
    out[5, 3] = P32**2
    out[5, 4] = 2*P32*P33
    out[5, 5] = P33**2
    out[5, 6] = 2*P31*P34
    out[5, 7] = 2*P32*P34
    out[5, 8] = 2*P33*P34
    out[5, 9] = P34**2
    return _batch_last(out)


def quadric_block(P, s):
    """L - s' R(P), one camera's 6 rows of B(s') (paper eq. (3), (4), appendix).

    Arguments P (..., 3, 4), s (...); leading axes broadcast. Returns (..., 6, 10).
    """
    P = _operand(P, (3, 4), 'P')
    s = _operand(s, (), 's')
    batch = np.broadcast_shapes(P.shape[:P.ndim - 2], s.shape)
    out, one = _output((6, 10) + batch, (P, s,))
    P11 = _component(P, (0, 0))
    P12 = _component(P, (0, 1))
    P13 = _component(P, (0, 2))
    P14 = _component(P, (0, 3))
    P21 = _component(P, (1, 0))
    P22 = _component(P, (1, 1))
    P23 = _component(P, (1, 2))
    P24 = _component(P, (1, 3))
    P31 = _component(P, (2, 0))
    P32 = _component(P, (2, 1))
    P33 = _component(P, (2, 2))
    P34 = _component(P, (2, 3))
    out[0, 0] = -P11**2*s + 1
    out[0, 1] = -2*P11*P12*s
    out[0, 2] = -2*P11*P13*s
    out[0, 3] = -P12**2*s
    out[0, 4] = -2*P12*P13*s
    out[0, 5] = -P13**2*s
    out[0, 6] = -2*P11*P14*s
    out[0, 7] = -2*P12*P14*s
    out[0, 8] = -2*P13*P14*s
    out[0, 9] = -P14**2*s
    out[1, 0] = -P11*P21*s
    out[1, 1] = -P11*P22*s - P12*P21*s + 1
    out[1, 2] = -P11*P23*s - P13*P21*s
    out[1, 3] = -P12*P22*s
    out[1, 4] = -P12*P23*s - P13*P22*s
    out[1, 5] = -P13*P23*s
    out[1, 6] = -P11*P24*s - P14*P21*s
    out[1, 7] = -P12*P24*s - P14*P22*s
    out[1, 8] = -P13*P24*s - P14*P23*s
    out[1, 9] = -P14*P24*s
    out[2, 0] = -P11*P31*s
    out[2, 1] = -P11*P32*s - P12*P31*s
    out[2, 2] = -P11*P33*s - P13*P31*s + 1
    out[2, 3] = -P12*P32*s
    out[2, 4] = -P12*P33*s - P13*P32*s
    out[2, 5] = -P13*P33*s
    out[2, 6] = -P11*P34*s - P14*P31*s
    out[2, 7] = -P12*P34*s - P14*P32*s
    out[2, 8] = -P13*P34*s - P14*P33*s
    out[2, 9] = -P14*P34*s
    out[3, 0] = -P21**2*s
    out[3, 1] = -2*P21*P22*s
    out[3, 2] = -2*P21*P23*s
    out[3, 3] = -P22**2*s + 1
    out[3, 4] = -2*P22*P23*s
    out[3, 5] = -P23**2*s
    out[3, 6] = -2*P21*P24*s
    out[3, 7] = -2*P22*P24*s
    out[3, 8] = -2*P23*P24*s
    out[3, 9] = -P24**2*s
    out[4, 0] = -P21*P31*s
    out[4, 1] = -P21*P32*s - P22*P31*s
    out[4, 2] = -P21*P33*s - P23*P31*s
    out[4, 3] = -P22*P32*s
    out[4, 4] = -P22*P33*s - P23*P32*s + 1
    out[4, 5] = -P23*P33*s
    out[4, 6] = -P21*P34*s - P24*P31*s
    out[4, 7] = -P22*P34*s - P24*P32*s
    out[4, 8] = -P23*P34*s - P24*P33*s
    out[4, 9] = -P24*P34*s
    out[5, 0] = -P31**2*s
    out[5, 1] = -2*P31*P32*s
    out[5, 2] = -2*P31*P33*s
    out[5, 3] = -P32**2*s
    out[5, 4] = -2*P32*P33*s
    out[5, 5] = -P33**2*s + 1
    out[5, 6] = -2*P31*P34*s
    out[5, 7] = -2*P32*P34*s
    out[5, 8] = -2*P33*P34*s
    out[5, 9] = -P34**2*s
    return _batch_last(out)
