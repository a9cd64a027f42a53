"""Generate selfcal's coefficient kernels from the SymPy derivation, for every target.

The symbolic sources are the derivations (symbolic/derivation.py for the coefficient families,
symbolic/jacobians.py for their derivatives), which import no printer. Every printer reads them
through one printing layer, :mod:`symbolic._printing` (the families, their generator order,
their entries term by term, the "generated file" notices); one printer per target:

* ``numpy``: batched NumPy kernels and derivative kernels, ``selfcal/_generated/`` (printed
  here);
* ``array-api``: kernels for any array-API library, ``selfcal/_generated_xp/``
  (:mod:`symbolic.codegen_xp`);
* ``c``: the header-only C99 / C++ ``kernels/c/selfcal_kernels.h`` and its README
  (:mod:`symbolic.codegen_c`, :mod:`symbolic.kernel_readme`);
* ``chain``: the fused Monte Carlo chain (blocks, row normalisation, Jacobi singular values)
  in C, ``selfcal/_generated_chain/`` (:mod:`symbolic.codegen_chain`).

``python -m symbolic.codegen`` rewrites every target; ``python -m symbolic.codegen --check``
renders them in memory and exits with status 1 and a unified diff when a committed file
differs from what the derivation gives (``--target`` restricts both to some targets,
``--root`` reads and writes another tree).

The NumPy printer is our own (not ``lambdify``): each entry is expanded into a polynomial with
integer coefficients and printed term by term in SymPy's lexicographic monomial order, so the
output is stable across SymPy versions, constant entries are filled with a zero or one of the
input's own element type, and the kernels run unchanged on float64 arrays, on object arrays of
mpmath numbers, SymPy Rationals or python-flint ``fmpq``.
"""

from __future__ import annotations

import argparse
import difflib
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from symbolic import codegen_c, codegen_chain, codegen_xp, kernel_readme
from symbolic._printing import (
    constant,
    derivative_families,
    expression,
    generators,
    kernel_families,
    python_notice,
    python_power,
    used_symbols,
)
from symbolic.derivation import Family

__all__ = [
    "DEFAULT_OUTPUT_DIR",
    "ROOT",
    "TARGETS",
    "Target",
    "check",
    "generate",
    "main",
    "render",
    "render_targets",
]

#: The repository root: every target's directory is relative to it.
ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUTPUT_DIR = ROOT / "selfcal" / "_generated"

HEADER = python_notice(
    "symbolic/derivation.py (SymPy derivation of the coefficient families)", "symbolic/codegen.py"
)
#: The notice of ``jacobians.py``: printed here from the derivative families.
JACOBIANS_HEADER = python_notice(
    "symbolic/jacobians.py (SymPy derivation of the derivative kernels)", "symbolic/codegen.py"
)

RUNTIME = '''\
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
'''


def _kernel(family: Family) -> str:
    """One NumPy kernel: the family's entries, each one contiguous elementwise expression."""
    matrix = family.matrix
    rows, cols = matrix.shape
    gens = generators(family)
    used = used_symbols(family)
    args = [name for name, _ in family.inputs]
    shapes = ", ".join(
        f"{name} (..., {', '.join(map(str, trailing))})" if trailing else f"{name} (...)"
        for name, trailing in family.inputs
    )
    lines = [
        f"def {family.name}({', '.join(args)}):",
        f'    """{family.identity}.',
        "",
        f"    Arguments {shapes}; leading axes broadcast. Returns (..., {rows}, {cols}).",
        '    """',
    ]
    for name, trailing in family.inputs:
        lines.append(f"    {name} = _operand({name}, {trailing!r}, {name!r})")
    batch_parts = []
    for name, trailing in family.inputs:
        batch_parts.append(f"{name}.shape[:{name}.ndim - {len(trailing)}]" if trailing else f"{name}.shape")
    lines.append(f"    batch = np.broadcast_shapes({', '.join(batch_parts)})")
    lines.append(f"    out, one = _output(({rows}, {cols}) + batch, ({', '.join(args)},))")
    for sym in gens:
        if sym not in used:
            continue
        arg, index = family.components[sym]
        if index:
            lines.append(f"    {sym.name} = _component({arg}, {tuple(index)!r})")
        elif sym.name != arg:
            lines.append(f"    {sym.name} = {arg}")
    for i in range(rows):
        for j in range(cols):
            value = constant(matrix[i, j])
            if value == 0:
                continue
            if value is not None:
                text = "one" if value == 1 else f"{value} * one"
            else:
                text = expression(matrix[i, j], gens, python_power)
            lines.append(f"    out[{i}, {j}] = {text}")
    lines.append("    return _batch_last(out)")
    return "\n".join(lines) + "\n"


def _module(header: str, doc: list[str], fams: tuple[Family, ...]) -> str:
    """A generated NumPy module: notice, docstring, runtime, ``__all__`` and one kernel a
    family."""
    body = [header, *doc, "", RUNTIME, "__all__ = [" + ", ".join(repr(f.name) for f in fams) + "]", ""]
    for family in fams:
        body.append("")
        body.append(_kernel(family))
    return "\n".join(body).rstrip() + "\n"


def render() -> dict[str, str]:
    """The generated files, as a mapping from file name to text."""
    fams = kernel_families()
    names = [f.name for f in fams]
    kernels = _module(
        HEADER,
        [
            '"""Batched coefficient kernels of selfcal, generated from the SymPy derivation.',
            "",
            "Each kernel takes arrays with leading batch axes that broadcast against each other and",
            "returns the coefficient matrices with those leading axes. float64 in, float64 out; object",
            "arrays (mpmath, SymPy, python-flint numbers) in, object arrays out, computed exactly as the",
            "numbers' own arithmetic does.",
            '"""',
        ],
        fams,
    )
    init = (
        HEADER
        + '"""Generated kernels (see kernels.py)."""\n\n'
        + "from selfcal._generated.kernels import "
        + ", ".join(names)
        + "\n\n__all__ = ["
        + ", ".join(repr(n) for n in names)
        + "]\n"
    )
    derivatives = _module(
        JACOBIANS_HEADER,
        [
            '"""Batched derivative kernels of selfcal, generated from the SymPy derivation.',
            "",
            "Same conventions as kernels.py: leading batch axes broadcast; float64 in, float64 out;",
            "object arrays (mpmath, SymPy, python-flint numbers) in, object arrays out, exactly.",
            '"""',
        ],
        derivative_families(),
    )
    return {"__init__.py": init, "kernels.py": kernels, "jacobians.py": derivatives}


def _render_c() -> dict[str, str]:
    return {
        codegen_c.HEADER_NAME: codegen_c.render_header(),
        "README.md": kernel_readme.render_readme("c"),
    }


@dataclass(frozen=True)
class Target:
    """One printer's output: ``render()`` gives the files of ``directory`` (relative to the
    repository root), file name to text."""

    name: str
    directory: Path
    render: Callable[[], dict[str, str]]


TARGETS: tuple[Target, ...] = (
    Target("numpy", Path("selfcal/_generated"), render),
    Target("array-api", Path("selfcal/_generated_xp"), codegen_xp.render),
    Target("c", Path("kernels/c"), _render_c),
    Target("chain", Path("selfcal/_generated_chain"), codegen_chain.render),
)
_BY_NAME = {t.name: t for t in TARGETS}


def _targets(names: Sequence[str] | None) -> list[Target]:
    if names is None:
        return list(TARGETS)
    unknown = [n for n in names if n not in _BY_NAME]
    if unknown:
        raise ValueError(f"target: expected some of {list(_BY_NAME)} but got {unknown}")
    return [_BY_NAME[n] for n in dict.fromkeys(names)]


def render_targets(names: Sequence[str] | None = None) -> dict[str, dict[str, str]]:
    """Every target's files (or those of ``names``): target name -> file name -> text."""
    return {t.name: t.render() for t in _targets(names)}


def generate(root: str | Path = ROOT, targets: Sequence[str] | None = None) -> list[Path]:
    """Write the targets' files under ``root``; returns the paths written."""
    written = []
    for target in _targets(targets):
        out = Path(root) / target.directory
        out.mkdir(parents=True, exist_ok=True)
        for name, text in target.render().items():
            path = out / name
            path.write_text(text, encoding="utf-8")
            written.append(path)
    return written


def _diff(expected: dict[str, str], directory: Path) -> Iterable[str]:
    for name, text in expected.items():
        path = directory / name
        current = path.read_text(encoding="utf-8") if path.exists() else ""
        if current != text:
            yield from difflib.unified_diff(
                current.splitlines(keepends=True),
                text.splitlines(keepends=True),
                fromfile=f"{path} (committed)",
                tofile=f"{path} (from the derivation)",
            )
            if not path.exists():
                yield f"{path}: missing\n"


def check(root: str | Path = ROOT, targets: Sequence[str] | None = None) -> list[str]:
    """The unified diff between the committed files under ``root`` and the derivation, over
    every target (or those of ``targets``); empty when current."""
    return [
        line
        for target in _targets(targets)
        for line in _diff(target.render(), Path(root) / target.directory)
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m symbolic.codegen",
        description="Generate selfcal's coefficient kernels from the SymPy derivation.",
    )
    parser.add_argument("--check", action="store_true", help="fail with a diff on any drift")
    parser.add_argument(
        "--target",
        action="append",
        choices=list(_BY_NAME),
        help="only this target (repeatable; default: all)",
    )
    parser.add_argument(
        "--root", type=Path, default=ROOT, help="tree the targets' folders are in (default: repo)"
    )
    args = parser.parse_args(argv)
    chosen = _targets(args.target)
    names = [t.name for t in chosen]
    if args.check:
        diff = check(args.root, names)
        if diff:
            sys.stdout.writelines(diff)
            print(
                f"\n{args.root}: generated kernels drift from symbolic/derivation.py; "
                "run `python -m symbolic.codegen`",
                file=sys.stderr,
            )
            return 1
        folders = ", ".join(str(t.directory) for t in chosen)
        print(f"{args.root}: generated kernels are current ({folders})")
        return 0
    for path in generate(args.root, names):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
