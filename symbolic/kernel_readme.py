"""The README that goes with the exported kernels (C header, array-API module).

Everything it states is read from the derivation (vech orders, identities, shapes, the
function list) and from the appendix audit (the corrections of the printed appendix that the
derived kernels embody, symbolic/appendix_audit.py, audit_reports/appendix.md).
"""

from __future__ import annotations

from symbolic import codegen_c
from symbolic._printing import kernel_families
from symbolic.derivation import VECH3_INDEX, VECH4_INDEX

__all__ = ["TARGET_FILES", "render_readme"]

#: The kernel file each export target ships, besides README.md.
TARGET_FILES = {"c": codegen_c.HEADER_NAME, "array-api": "selfcal_kernels.py"}

_MATRIX_KEYS = ("kruppa.L", "kruppa.R", "quadric.R", "quadric.L")


def _vech_text(index: tuple[tuple[int, int], ...], letter: str) -> str:
    return ", ".join(f"{letter}{i + 1}{j + 1}" for i, j in index)


def _corrections() -> list[str]:
    from symbolic.appendix import TRANSCRIPTION
    from symbolic.appendix_audit import comparison_from_matrix

    rows = [
        "| entry | printed | derived (what the kernels compute) | kind | note |",
        "|---|---|---|---|---|",
    ]
    for key in _MATRIX_KEYS:
        for d in comparison_from_matrix(TRANSCRIPTION.matrix(key)).discrepancies:
            where = key if d.row is None else f"{key}[{d.row},{d.col}]"
            rows.append(f"| {where} | `{d.printed}` | `{d.derived}` | {d.kind} | {d.note} |")
    return rows


def _functions(target: str) -> list[str]:
    if target == "c":
        return ["```c", *codegen_c.prototypes(), "```"]
    lines = ["```python"]
    for family in kernel_families():
        rows, cols = family.matrix.shape
        args = ", ".join(name for name, _ in family.inputs)
        lines.append(f"{family.name}({args})  # -> (..., {rows}, {cols})")
    lines.append("```")
    return lines


def _usage(target: str) -> list[str]:
    if target == "c":
        return [
            "```c",
            f'#include "{codegen_c.HEADER_NAME}"',
            "double F[9] = {...}, e[3] = {...}, s = ..., A_k[36];",
            "selfcal_kruppa_block(F, e, s, A_k);  /* 6 x 6, row-major */",
            "```",
            "",
            "Header only: `cc -std=c99 -I. my.c` or `c++ -std=c++17 -I. my.cpp`; no library to",
            "link. The batched `_n` functions take `size_t n` first and contiguous arrays of n",
            "items (for `kruppa_block_n`: F 9, e 3, s 1 and out 36 doubles per item).",
            "",
            "Compiled without floating-point contraction (`-ffp-contract=off`, the default of GCC",
            "and Clang with `-std=c99` / `-std=c++17`) the values equal selfcal's float64 kernels",
            "to the last bit; with contraction (`-ffp-contract=fast`, `-march=native`) each entry",
            "stays within a few ulp of the size of its terms.",
        ]
    return [
        "```python",
        "import selfcal_kernels  # needs array-api-compat",
        "A = selfcal_kernels.kruppa_block(F, e, s)  # F (..., 3, 3), e (..., 3), s (...)",
        "```",
        "",
        "Arrays of any library implementing the Python array API standard (NumPy, CuPy,",
        "PyTorch, JAX, array-api-strict, ...) go in; an array of the same library, on the same",
        "device, comes out. Leading axes broadcast. Inside selfcal the same functions are",
        "`selfcal.kernels`.",
    ]


def render_readme(target: str) -> str:
    """README.md of an export target (``"c"`` or ``"array-api"``)."""
    if target not in TARGET_FILES:
        raise ValueError(f"target: expected one of {sorted(TARGET_FILES)} but got {target!r}")
    title = {"c": "C99 / C++ header", "array-api": "Python array-API module"}[target]
    lines = [
        "<!-- GENERATED FILE -- DO NOT EDIT. Source: symbolic/derivation.py, written by",
        "symbolic/kernel_readme.py (`python -m symbolic.codegen`, `selfcal export`). -->",
        f"# selfcal coefficient kernels: {title}",
        "",
        f"`{TARGET_FILES[target]}` holds the coefficient blocks of the Kruppa matrix A(s) and of",
        "the absolute-dual-quadric matrix B(s') of Huang, Sun and Hu, \"Analysis on the",
        'Robustness of Camera Self-calibration in Terms of Conditioning Number" (Acta',
        "Automatica Sinica, 2006, appendix), printed from selfcal's SymPy derivation.",
        "",
        "## Usage",
        "",
        *_usage(target),
        "",
        "## Functions",
        "",
        *_functions(target),
        "",
        "## Conventions",
        "",
        f"- Unknowns: `x = vech(C) = ({_vech_text(VECH3_INDEX, 'c')})` for `C = K K^T`, the dual",
        "  image of the absolute conic;",
        f"  `y = vech(Omega*) = ({_vech_text(VECH4_INDEX, 'O')})`, the appendix's order.",
        f"- Rows: the order ({', '.join(f'{i + 1}{j + 1}' for i, j in VECH3_INDEX)}) of the"
        " symmetric 3x3 equation.",
        "- Every unknown appears once, so an off-diagonal unknown carries the factor 2 where it",
        "  occurs twice in an entry; `[e]_x v = e x v`.",
        "- Arrays are row-major: `F[3*i + j]`, `P[4*i + j]`, block entry (i, j) at",
        "  `out[cols*i + j]` (C); trailing axes (3, 3), (3,), (3, 4) and (6, cols) (array API).",
        "- Kruppa, pair (1, k): F maps image 1 to image k, e = e'_k is camera 1's centre seen",
        "  in image k, s = s_k is the Kruppa scale (1 / det(K)^2 for the exact F and e');",
        "  A(s) stacks one block per pair and `A(s) x = 0`.",
        "- Dual quadric: cameras in the frame where camera 1 is `[I | 0]`; B(s') stacks one",
        "  block per camera 2..n and `B(1) y = 0`.",
        "",
        "## Identities (each kernel is derived from one)",
        "",
        *[f"- `{family.name}`: {family.identity}" for family in kernel_families()],
        "",
        "## Corrections of the printed appendix these kernels embody",
        "",
        "The kernels are derived, not copied from the paper; where the printed appendix differs",
        "from the derivation (audit_reports/appendix.md) they compute the derived entry:",
        "",
        *_corrections(),
        "",
    ]
    return "\n".join(lines)
