"""C99 printer of the SymPy derivation: the header-only ``kernels/c/selfcal_kernels.h``.

One ``static inline`` function per registry entry, on row-major ``double`` arrays, in the vech
and row order of selfcal (symbolic/derivation.py), plus a batched ``_n`` variant on
contiguous arrays. The header depends on ``<stddef.h>`` only, allocates nothing, keeps no state
and is valid C++ as well.

Each entry is printed from the same term list, in the same order and with the same
parentheses as the NumPy kernels of ``selfcal/_generated`` (see :mod:`symbolic._printing`), so
compiled without floating-point contraction (``-ffp-contract=off``, the default of GCC and
Clang in ISO C mode) the C kernels give the NumPy kernels' float64 values to the last bit.

A new kernel (a derivative family, say) is one :class:`CKernel` entry in :data:`REGISTRY`
naming a family of :func:`symbolic._printing.family` (a coefficient or a derivative family).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import prod

from symbolic import _printing
from symbolic._printing import (
    c_integer,
    constant,
    expression,
    generators,
    square_power,
    used_symbols,
)
from symbolic.derivation import Family

__all__ = [
    "CKernel",
    "HEADER_NAME",
    "REGISTRY",
    "PREFIX",
    "function_name",
    "parameters",
    "prototype",
    "prototypes",
    "render_header",
    "wrapper_source",
]

HEADER_NAME = "selfcal_kernels.h"
PREFIX = "selfcal_"


@dataclass(frozen=True)
class CKernel:
    """One C function of the header.

    Attributes
    ----------
    family : str
        Name of a coefficient or derivative family (:func:`symbolic._printing.family`); the
        C function is ``selfcal_<family>`` (and ``selfcal_<family>_n``, batched).
    output : str
        Name of the output parameter.
    inputs : tuple of str or None
        The family's arguments the C function takes, in the family's order; ``None`` for all.
        An argument may be left out only when no entry depends on it (``quadric_L``).
    """

    family: str
    output: str
    inputs: tuple[str, ...] | None = None


REGISTRY: tuple[CKernel, ...] = (
    CKernel("kruppa_L", "L"),
    CKernel("kruppa_R", "R"),
    CKernel("kruppa_block", "out"),
    CKernel("quadric_L", "L", inputs=()),
    CKernel("quadric_R", "R"),
    CKernel("quadric_block", "out"),
    # derivative kernels of the covariance propagation (symbolic/jacobians.py)
    CKernel("kruppa_block_jacobian", "J"),
    CKernel("quadric_block_jacobian", "J"),
    CKernel("conic_jacobian_from_intrinsics", "J"),
)

HEADER = """\
/* GENERATED FILE -- DO NOT EDIT.
 * Source: symbolic/derivation.py (SymPy derivation of the coefficient families) and
 * symbolic/jacobians.py (their derivatives, for the covariance propagation),
 * printed by symbolic/codegen_c.py. Regenerate with `python -m symbolic.codegen`;
 * `python -m symbolic.codegen --check` fails when this file drifts from the derivation.
 */
"""

PREAMBLE = """\
/* Coefficient kernels of selfcal (Huang, Sun and Hu, "Analysis on the Robustness of Camera
 * Self-calibration in Terms of Conditioning Number", Acta Automatica Sinica 2006, appendix),
 * for C99 and C++.
 *
 * Conventions
 * - Arrays are row-major double: F[3*i + j] = F_(i+1)(j+1), P[4*i + j], e = (e1, e2, e3);
 *   a 6 x c output block has entry (i, j) at out[c*i + j].
 * - Unknowns x = vech(C) = (c11, c12, c13, c22, c23, c33) for C = K K^T (the dual image of
 *   the absolute conic), y = vech(Omega*) = (O11, O12, O13, O22, O23, O33, O14, O24, O34, O44).
 * - Rows follow the order (11, 12, 13, 22, 23, 33) of the symmetric 3x3 equation.
 * - [e]_x is the cross-product matrix, [e]_x v = e x v.
 * - Kruppa, pair (1, k): F maps image 1 to image k, e = e'_k is camera 1's centre in image k,
 *   s = s_k the Kruppa scale; A(s) stacks one 6 x 6 block L(F) - s R(e) per pair.
 * - Dual quadric, camera k in the frame where camera 1 is [I | 0]: B(s') stacks one 6 x 10
 *   block L - s' R(P) per camera.
 *
 * Compiled without floating-point contraction (-ffp-contract=off; the default of GCC and
 * Clang in ISO mode, -std=c99 / -std=c++17) the values equal selfcal's float64 kernels to the
 * last bit. No allocation, no global state; the only dependency is <stddef.h>.
 */
"""


def function_name(kernel: CKernel, batched: bool = False) -> str:
    """``selfcal_<family>`` or ``selfcal_<family>_n``."""
    return PREFIX + kernel.family + ("_n" if batched else "")


def _family(kernel: CKernel) -> Family:
    return _printing.family(kernel.family)


def _inputs(kernel: CKernel, family: Family) -> list[tuple[str, tuple[int, ...]]]:
    if kernel.inputs is None:
        return list(family.inputs)
    shapes = dict(family.inputs)
    unknown = [name for name in kernel.inputs if name not in shapes]
    if unknown:
        raise ValueError(f"inputs: expected arguments of {family.name} but got {unknown}")
    used_args = {family.components[sym][0] for sym in used_symbols(family)}
    dropped = used_args - set(kernel.inputs)
    if dropped:
        raise ValueError(f"inputs: {family.name} depends on {sorted(dropped)}, which are left out")
    return [(name, shape) for name, shape in family.inputs if name in kernel.inputs]


def parameters(kernel: CKernel) -> tuple[list[tuple[str, int]], tuple[str, int]]:
    """The C function's inputs as ``(name, doubles per item)`` (0 for a scalar ``double``) and
    its output as ``(name, doubles per item)``."""
    family = _family(kernel)
    rows, cols = family.matrix.shape
    inputs = [(name, prod(shape) if shape else 0) for name, shape in _inputs(kernel, family)]
    return inputs, (kernel.output, rows * cols)


def _parameters(kernel: CKernel, batched: bool) -> list[str]:
    family = _family(kernel)
    rows, cols = family.matrix.shape
    params = ["size_t n"] if batched else []
    for name, shape in _inputs(kernel, family):
        if batched:
            params.append(f"const double *{name}")
        elif shape:
            params.append(f"const double {name}[{prod(shape)}]")
        else:
            params.append(f"double {name}")
    params.append(
        f"double *{kernel.output}" if batched else f"double {kernel.output}[{rows * cols}]"
    )
    return params


def prototype(kernel: CKernel, batched: bool = False, name: str | None = None) -> str:
    """``void selfcal_<family>(...)``, without qualifiers or semicolon."""
    params = ", ".join(_parameters(kernel, batched))
    return f"void {name or function_name(kernel, batched)}({params})"


def prototypes(prefix: str = PREFIX) -> list[str]:
    """Every function's prototype (single, then batched), names starting with ``prefix``."""
    out = []
    for kernel in REGISTRY:
        for batched in (False, True):
            name = prefix + kernel.family + ("_n" if batched else "")
            out.append(prototype(kernel, batched, name) + ";")
    return out


def _shape_text(shape: tuple[int, ...]) -> str:
    return " x ".join(map(str, shape)) if shape else "scalar"


def _single(kernel: CKernel) -> str:
    family = _family(kernel)
    rows, cols = family.matrix.shape
    gens = generators(family)
    used = used_symbols(family)
    inputs = _inputs(kernel, family)
    described = ", ".join(f"{name} ({_shape_text(shape)})" for name, shape in inputs)
    lines = [
        f"/* {family.identity}.",
        f" * {described + '; ' if described else ''}"
        f"{kernel.output}: {rows} x {cols}, row-major. */",
        f"static inline {prototype(kernel)}",
        "{",
    ]
    for sym in gens:
        if sym not in used:
            continue
        arg, index = family.components[sym]
        shape = dict(family.inputs)[arg]
        if index:
            flat = index[0] * (shape[1] if len(shape) == 2 else 1) + (
                index[1] if len(index) == 2 else 0
            )
            lines.append(f"    const double {sym.name} = {arg}[{flat}];")
        elif sym.name != arg:
            lines.append(f"    const double {sym.name} = {arg};")
    for i in range(rows):
        for j in range(cols):
            value = constant(family.matrix[i, j])
            text = (
                c_integer(value)
                if value is not None
                else expression(family.matrix[i, j], gens, square_power, c_integer)
            )
            lines.append(f"    {kernel.output}[{cols * i + j}] = {text};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _batched(kernel: CKernel) -> str:
    family = _family(kernel)
    rows, cols = family.matrix.shape
    inputs = _inputs(kernel, family)
    args = []
    for name, shape in inputs:
        args.append(f"{name} + {prod(shape)} * k" if shape else f"{name}[k]")
    args.append(f"{kernel.output} + {rows * cols} * k")
    strides = ", ".join(
        f"{name} {prod(shape)} doubles" if shape else f"{name} 1 double" for name, shape in inputs
    )
    lines = [
        f"/* {function_name(kernel)} on n contiguous items"
        f" ({strides + ', ' if strides else ''}{kernel.output} {rows * cols} doubles per item). */",
        f"static inline {prototype(kernel, batched=True)}",
        "{",
        "    size_t k;",
        "    for (k = 0; k < n; ++k) {",
        f"        {function_name(kernel)}({', '.join(args)});",
        "    }",
        "}",
    ]
    return "\n".join(lines) + "\n"


def render_header() -> str:
    """The text of ``selfcal_kernels.h``."""
    parts = [
        HEADER,
        PREAMBLE,
        "#ifndef SELFCAL_KERNELS_H",
        "#define SELFCAL_KERNELS_H",
        "",
        "#include <stddef.h>",
        "",
    ]
    for kernel in REGISTRY:
        parts.append(_single(kernel))
        parts.append(_batched(kernel))
    parts.append("#endif /* SELFCAL_KERNELS_H */")
    return "\n".join(parts) + "\n"


def wrapper_source(prefix: str, header: str = HEADER_NAME) -> str:
    """A C file exporting every kernel as a non-inline function ``<prefix><family>[_n]``, for
    building a shared library (cffi, ctypes) from the header."""
    lines = [f'#include "{header}"', ""]
    for kernel in REGISTRY:
        family = _family(kernel)
        for batched in (False, True):
            names = ["n"] if batched else []
            names += [name for name, _ in _inputs(kernel, family)] + [kernel.output]
            exported = prefix + kernel.family + ("_n" if batched else "")
            lines.append(prototype(kernel, batched, exported))
            lines.append("{")
            lines.append(f"    {function_name(kernel, batched)}({', '.join(names)});")
            lines.append("}")
            lines.append("")
    return "\n".join(lines)
