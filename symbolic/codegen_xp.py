"""Array-API printer of the SymPy derivation: ``selfcal/_generated_xp/``.

The kernels run on arrays of any library implementing the Python array API standard, through
``array-api-compat`` (NumPy, CuPy, PyTorch, JAX, Dask, array-api-strict): an array of one
library in, an array of the same library (and device) out. The generated module imports
nothing but ``array_api_compat``, so ``selfcal export --target array-api`` ships it alone.

Entries are printed from the same term list and in the same order as the NumPy kernels of
``selfcal/_generated`` (see :mod:`symbolic._printing`); squares are printed as ``(x*x)``, which
is what NumPy's ``x**2`` computes, so the values do not depend on a library's ``pow``.
"""

from __future__ import annotations

from symbolic._printing import (
    constant,
    expression,
    generators,
    kernel_families,
    python_notice,
    square_power,
    used_symbols,
)
from symbolic.derivation import Family

__all__ = ["MODULE_NAME", "render"]

MODULE_NAME = "kernels.py"

HEADER = python_notice(
    "symbolic/derivation.py (SymPy derivation of the coefficient families)",
    "symbolic/codegen_xp.py",
)

DOC = '''\
"""Coefficient kernels of selfcal for any array library of the Python array API standard.

Each kernel takes arrays with leading batch axes that broadcast against each other and returns
the coefficient matrices with those leading axes, as an array of the arguments' library on
their device. Lists and Python numbers are converted with the arguments' library (NumPy when
no argument is an array). Integer and boolean arrays are computed in float64; real floating
arrays keep their type, promoted together (float32 with float64 gives float64).

Conventions: x = vech(C) = (c11, c12, c13, c22, c23, c33), y = vech(Omega*) = (O11, O12, O13,
O22, O23, O33, O14, O24, O34, O44); rows in the order (11, 12, 13, 22, 23, 33); [e]_x v = e x v.
"""
'''

RUNTIME = '''\
import array_api_compat


def _namespace(values):
    """The array namespace and device of the array arguments (NumPy's when there are none)."""
    arrays = [v for v in values if array_api_compat.is_array_api_obj(v)]
    if not arrays:
        import numpy

        arrays = [numpy.asarray(0.0)]
    xp = array_api_compat.array_namespace(*arrays)
    return xp, array_api_compat.device(arrays[0])


def _operand(xp, device, value, trailing, name):
    """An array of real floating type (float64 for integers, booleans and non-arrays)."""
    if not array_api_compat.is_array_api_obj(value):
        value = xp.asarray(value, dtype=xp.float64, device=device)
    if xp.isdtype(value.dtype, "complex floating"):
        raise TypeError(f"{name}: expected a real array but got dtype {value.dtype}")
    if not xp.isdtype(value.dtype, "real floating"):
        value = xp.astype(value, xp.float64)
    shape = tuple(value.shape)
    if len(shape) < len(trailing) or shape[len(shape) - len(trailing):] != trailing:
        raise ValueError(
            f"{name}: expected an array of shape (..., {', '.join(map(str, trailing))})"
            f" but got shape {shape}"
        )
    return value


def _broadcast(xp, operands, trailing):
    """The operands in one floating type, broadcast to one batch shape (+ their trailing axes)."""
    batch = ()
    shapes = []
    for value, tail in zip(operands, trailing):
        lead = tuple(value.shape)[: len(value.shape) - len(tail)]
        shapes.append(lead)
        width = max(len(batch), len(lead))
        a = (1,) * (width - len(batch)) + batch
        b = (1,) * (width - len(lead)) + lead
        if any(p != q and 1 not in (p, q) for p, q in zip(a, b)):
            raise ValueError(
                f"expected leading axes that broadcast together but got {', '.join(map(str, shapes))}"
            )
        batch = tuple(q if p == 1 else p for p, q in zip(a, b))
    dtype = xp.result_type(*operands)
    out = []
    for value, tail in zip(operands, trailing):
        if value.dtype != dtype:
            value = xp.astype(value, dtype)
        if tuple(value.shape) != batch + tail:
            value = xp.broadcast_to(value, batch + tail)
        out.append(value)
    return out, batch, dtype


def _assemble(xp, entries, batch, shape):
    """(rows * cols entries of shape batch) -> array (*batch, rows, cols), row-major."""
    return xp.reshape(xp.stack(entries, axis=-1), batch + shape)
'''


def _index_text(index: tuple[int, ...]) -> str:
    return ", ".join(str(i) for i in index)


def _kernel(family: Family) -> str:
    rows, cols = family.matrix.shape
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
        f"    xp, device = _namespace(({', '.join(args)},))",
    ]
    for name, trailing in family.inputs:
        lines.append(f"    {name} = _operand(xp, device, {name}, {trailing!r}, {name!r})")
    trailing_all = ", ".join(repr(t) for _, t in family.inputs)
    lines.append(
        f"    ({', '.join(args)},), batch, dtype = _broadcast(xp, ({', '.join(args)},),"
        f" ({trailing_all},))"
    )
    for sym in gens:
        if sym not in used:
            continue
        arg, index = family.components[sym]
        if index:
            lines.append(f"    {sym.name} = {arg}[..., {_index_text(index)}]")
        elif sym.name != arg:
            lines.append(f"    {sym.name} = {arg}")
    entries = []
    needs_zero = needs_one = False
    for i in range(rows):
        for j in range(cols):
            value = constant(family.matrix[i, j])
            if value == 0:
                needs_zero = True
                entries.append("zero")
            elif value is not None:
                if value != 1:
                    raise ValueError(f"constant entry {value}: only 0 and 1 are printed")
                needs_one = True
                entries.append("one")
            else:
                entries.append(expression(family.matrix[i, j], gens, square_power))
    if needs_zero:
        lines.append("    zero = xp.zeros(batch, dtype=dtype, device=device)")
    if needs_one:
        lines.append("    one = xp.ones(batch, dtype=dtype, device=device)")
    lines.append("    entries = [")
    for k, text in enumerate(entries):
        lines.append(f"        {text},  # ({k // cols}, {k % cols})")
    lines.append("    ]")
    lines.append(f"    return _assemble(xp, entries, batch, ({rows}, {cols}))")
    return "\n".join(lines) + "\n"


def render() -> dict[str, str]:
    """The generated files of ``selfcal/_generated_xp``, file name to text."""
    fams = kernel_families()
    names = [f.name for f in fams]
    all_line = "__all__ = [" + ", ".join(repr(n) for n in names) + "]"
    body = [HEADER, DOC, RUNTIME, all_line, ""]
    for family in fams:
        body.append("")
        body.append(_kernel(family))
    module = "\n".join(body).rstrip() + "\n"
    init = (
        HEADER
        + '"""Generated array-API kernels (see kernels.py)."""\n\n'
        + "from selfcal._generated_xp.kernels import "
        + ", ".join(names)
        + "\n\n"
        + all_line
        + "\n"
    )
    return {"__init__.py": init, MODULE_NAME: module}
