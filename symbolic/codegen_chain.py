"""C printer of the fused Monte Carlo chain: ``selfcal/_generated_chain/``.

The chain of one Monte Carlo trial after its motion is drawn (paper sections 3.3, 4, 5): the
coefficient blocks of A(s) and B(s'), the row normalisation (remark 3) and the singular values,
for many trials at a time in structure-of-arrays lanes: a group of :data:`UNROLL` vectors of
:data:`VECTOR` doubles (one SIMD register of the target) holds that many trials side by side.
Two parts:

* the blocks ``L(F) - s R(e)`` and ``L - s' R(P)``, printed here from the derivation through
  :mod:`symbolic._printing`, with the terms, order and parentheses of every other target (so
  compiled without contraction they equal the NumPy kernels' float64 blocks to the last bit);
* the runtime, ``symbolic/chain_runtime.c`` (hand-written C: the checks of
  :func:`selfcal.kruppa_matrix`, the row normalisation, Householder QR and the one-sided
  Jacobi SVD of Drmac and Veselic), copied in verbatim.

``chain.c`` is one translation unit depending on the C standard library only;
``__init__.py`` carries its file name, the cffi declarations and the constants the Python
side (:mod:`selfcal._fused`) reads.
"""

from __future__ import annotations

from math import prod
from pathlib import Path

from symbolic._printing import (
    c_integer,
    constant,
    expression,
    family,
    generators,
    python_notice,
    square_power,
    used_symbols,
)

__all__ = [
    "CDEF",
    "UNROLL",
    "VECTOR",
    "MAX_COLS",
    "MAX_SWEEPS",
    "RUNTIME_PATH",
    "SOURCE_NAME",
    "STATUS",
    "render",
]

SOURCE_NAME = "chain.c"
#: The hand-written part of chain.c.
RUNTIME_PATH = Path(__file__).resolve().parent / "chain_runtime.c"
#: Doubles in one chain_vd, by the compiler's target: one SIMD register (GCC splits a wider
#: vector into registers but does its comparisons and selects lane by lane in scalar code).
#: Which width a build has changes no value.
VECTOR = (("__AVX512F__", 8), ("__AVX__", 4), (None, 2))
#: Vectors per group: independent instruction chains (measured on the 2-core AVX2 machine:
#: the Jacobi sweeps of random 10 x 10 matrices took 6.5, 2.8, 2.5 and 2.9 us a trial with 1,
#: 2, 3 and 4 vectors a group, the whole chain of A(s) and B(s') 2.2, 1.9 and 2.0 us with 2,
#: 3 and 4; one chain waits on the latency of its sums, roots and divisions).
UNROLL = 3
#: The widest matrix the chain takes: the resection's twelve unknowns (its DLT system, whose
#: thin SVD :func:`selfcal._svd.thin_svd` takes from the chain; B(s') has ten).
MAX_COLS = 12
#: Sweeps after which a group that still rotates is flagged (LAPACK's xGESVJ allows 30).
MAX_SWEEPS = 30

#: Per-trial status codes of the chain: (C name, code, what it means). Nonzero codes are the
#: degenerate cases the NumPy chain raises on (and two the C side alone can meet).
STATUS: tuple[tuple[str, int, str], ...] = (
    ("OK", 0, "computed"),
    ("ZERO_F", 1, "a fundamental matrix is zero"),
    ("PURE_TRANSLATION", 2, "a Kruppa block vanishes identically (pure translation)"),
    ("ZERO_ROW", 3, "a row of the coefficient matrix is zero"),
    ("NOT_FINITE", 4, "an input or a coefficient is not finite"),
    ("NO_CONVERGENCE", 5, f"the Jacobi sweeps did not converge in {MAX_SWEEPS} sweeps"),
    ("BAD_SHAPE", 6, f"the matrix is not rows x cols with rows >= cols, 2 <= cols <= {MAX_COLS}"),
    ("NO_MEMORY", 7, "the work arrays could not be allocated"),
)

#: The exported functions (their definitions are in the runtime; declared ahead of it, so the
#: compiler checks that the two agree).
CDEF = """\
int selfcal_chain_lanes(void);
void selfcal_chain_kruppa(size_t n, size_t m, const double *F, const double *e,
                          const double *s, int normalize, int fixed,
                          double pure_translation_tol, double *sv, double *sv_fixed,
                          int *status);
void selfcal_chain_quadric(size_t n, size_t m, const double *P, const double *s, int normalize,
                           int fixed, double *sv, double *sv_fixed, int *status);
void selfcal_chain_singular_values(size_t n, size_t rows, int cols, const double *A,
                                   double *sv, int *status, int *sweeps);
void selfcal_chain_svd(size_t n, size_t rows, int cols, const double *A, double *sv,
                       double *Vt, double *Um, int *status, int *sweeps);
void selfcal_chain_scale_free(size_t n, size_t m, int c, const double *v, const double *L,
                              const double *R, double *r, double *J);
"""

#: The families printed as lane kernels: (C function, family).
_BLOCKS = (("chain_kruppa_block", "kruppa_block"), ("chain_quadric_block", "quadric_block"))

NOTICE = """\
/* GENERATED FILE -- DO NOT EDIT.
 * Source: symbolic/derivation.py (SymPy derivation of the coefficient blocks), printed by
 * symbolic/codegen_chain.py, and symbolic/chain_runtime.c (normalisation, QR and Jacobi SVD),
 * copied in. Regenerate with `python -m symbolic.codegen`;
 * `python -m symbolic.codegen --check` fails when this file drifts from its sources.
 */
"""

PREAMBLE = """\
/* The fused Monte Carlo chain of selfcal (Huang, Sun and Hu, "Analysis on the Robustness of
 * Camera Self-calibration in Terms of Conditioning Number", Acta Automatica Sinica 2006,
 * sections 3.3 to 5): coefficient blocks, row normalisation and singular values of A(s) and
 * B(s') for many trials at a time. Inputs are row-major double arrays, trial by trial:
 * F (n, m, 3, 3), e (n, m, 3), s (n, m) for the m pairs (1, k) of A(s); P (n, m, 3, 4),
 * s' (n, m) for the m cameras of B(s'). Singular values come out descending, (n, cols), and
 * for `sv_fixed` those of the matrix without column `fixed`, (n, cols - 1).
 *
 * Compile with GCC or Clang (vector extensions), without floating-point contraction and
 * without -ffast-math: -ffp-contract=off; -fno-math-errno and -fno-trapping-math let sqrt and
 * the selects vectorise and change no value.
 */
"""


VECTORS = """\
#if defined(__GNUC__) && !defined(__clang__)
/* vectors pass between the static functions of this file only: no ABI is involved */
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

/* One double of each of a group's trials (GCC and Clang vector extension: + - * / and
 * comparisons act lane by lane, a scalar operand stands for itself in every lane). */
typedef double chain_vd
    __attribute__((vector_size(SELFCAL_CHAIN_VECTOR * sizeof(double)), aligned(8)));
static const chain_vd chain_zero = {0};
"""


def _lane_kernel(function: str, name: str) -> str:
    """One block family on a group of trials: every input and output entry one chain_vd."""
    fam = family(name)
    rows, cols = fam.matrix.shape
    gens = generators(fam)
    used = used_symbols(fam)
    shapes = dict(fam.inputs)
    params = [f"const chain_vd *restrict in_{arg}" for arg, _ in fam.inputs]
    params += ["int u", "chain_vd *restrict out"]
    described = ", ".join(f"{arg} {prod(shape) if shape else 1}" for arg, shape in fam.inputs)
    lines = [
        f"/* {fam.identity},",
        " * on vector u of a group: in_<arg>[q * SELFCAL_CHAIN_UNROLL + u] is entry q of the",
        f" * argument ({described}), out[{cols} * i + j] entry (i, j). */",
        f"static void {function}({', '.join(params)})",
        "{",
    ]
    for sym in gens:
        if sym not in used:
            continue
        arg, index = fam.components[sym]
        shape = shapes[arg]
        flat = 0
        if index:
            flat = index[0] * (shape[1] if len(shape) == 2 else 1) + (
                index[1] if len(index) == 2 else 0
            )
        lines.append(
            f"    const chain_vd {sym.name} = in_{arg}[{flat} * SELFCAL_CHAIN_UNROLL + u];"
        )
    for i in range(rows):
        for j in range(cols):
            value = constant(fam.matrix[i, j])
            text = (
                f"chain_zero + {c_integer(value)}"
                if value is not None
                else expression(fam.matrix[i, j], gens, square_power, c_integer)
            )
            lines.append(f"    out[{cols * i + j}] = {text};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _source() -> str:
    widths = []
    for macro, lanes in VECTOR:
        if macro is None:
            widths += ["#else", f"#define SELFCAL_CHAIN_VECTOR {lanes}", "#endif"]
        else:
            keyword = "#if" if not widths else "#elif"
            widths += [f"{keyword} defined({macro})", f"#define SELFCAL_CHAIN_VECTOR {lanes}"]
    defines = [
        "/* doubles in one vector: one SIMD register of the target */",
        *widths,
        "/* vectors in one group of trials: independent instruction chains */",
        f"#define SELFCAL_CHAIN_UNROLL {UNROLL}",
        f"#define SELFCAL_CHAIN_MAX_COLS {MAX_COLS}",
        f"#define SELFCAL_CHAIN_MAX_SWEEPS {MAX_SWEEPS}",
        "/* a pair is orthogonal when |cos| <= sqrt(n) * this (LAPACK xGESVJ's criterion) */",
        "#define SELFCAL_CHAIN_JACOBI_TOL DBL_EPSILON",
    ]
    for cname, code, meaning in STATUS:
        defines.append(f"#define SELFCAL_CHAIN_{cname} {code} /* {meaning} */")
    parts = [
        NOTICE,
        PREAMBLE,
        "#include <float.h>",
        "#include <limits.h>",
        "#include <math.h>",
        "#include <stddef.h>",
        "#include <stdlib.h>",
        "",
        *defines,
        "",
        CDEF,
        VECTORS,
    ]
    for function, name in _BLOCKS:
        parts.append(_lane_kernel(function, name))
    parts.append(RUNTIME_PATH.read_text(encoding="utf-8"))
    return "\n".join(parts)


def _module() -> str:
    status = "\n".join(f"    {code}: {meaning!r}," for _, code, meaning in STATUS)
    names = "\n".join(f"{cname} = {code}" for cname, code, _ in STATUS)
    return (
        python_notice(
            "symbolic/derivation.py (SymPy derivation of the coefficient blocks)"
            " and symbolic/chain_runtime.c",
            "symbolic/codegen_chain.py",
        )
        + '"""The fused Monte Carlo chain: its C source (chain.c), the cffi declarations of its\n'
        + 'functions and the constants it was printed with."""\n\n'
        + f"SOURCE_NAME = {SOURCE_NAME!r}\n"
        + f"MAX_COLS = {MAX_COLS}\n"
        + f"MAX_SWEEPS = {MAX_SWEEPS}\n\n"
        + f'CDEF = """\\\n{CDEF}"""\n\n'
        + "#: status code -> what it means\n"
        + f"STATUS = {{\n{status}\n}}\n\n"
        + names
        + "\n"
    )


def render() -> dict[str, str]:
    """The files of ``selfcal/_generated_chain``, file name to text."""
    return {"__init__.py": _module(), SOURCE_NAME: _source()}
