"""The floors of the package: lower floors never import higher ones, and no import circles.

Every ``import`` / ``from ... import`` statement of every module under ``selfcal/`` and
``symbolic/`` (at module level or inside a function: a lazy import is still a dependency) is
read with ``ast`` and resolved to the module it names. The floors are selfcal's; the circles
are looked for in both packages together, so a circle inside symbolic/ (the derivations and
their printers) fails as one inside selfcal does. The package face ``selfcal/__init__.py``
resolves the public subpackages and the moved names by ``importlib`` at attribute access;
those are names, not import statements, and are not dependencies of the floors.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "selfcal"
#: The packages whose imports make the graph: selfcal (on floors) and symbolic (the derivations
#: and the printers, which selfcal reads at build and export time).
PACKAGES = ("selfcal", "symbolic")

#: The floors, lowest first: (name, module patterns). A pattern ending in ``.*`` is a
#: subpackage (its ``__init__`` and every module in it); otherwise one module.
FLOORS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("generated", ("selfcal._generated.*", "selfcal._generated_xp.*", "selfcal._generated_chain.*")),
    (
        "ground",
        (
            "selfcal._vech",
            "selfcal._geometry",
            "selfcal._matrices",
            "selfcal._linalg",
            "selfcal._validation",
            "selfcal._random",
            "selfcal._io",
            "selfcal._figure_ticks",
            "selfcal._fused",
            "selfcal._svd",
        ),
    ),
    ("datasets", ("selfcal.datasets.*",)),
    (
        "pipeline",
        (
            "selfcal._motions",
            "selfcal._simulate",
            "selfcal._calibrate",
            "selfcal._montecarlo",
            "selfcal._executor",
            "selfcal._diagnosis_thresholds",
            "selfcal._diagnose",
            "selfcal._diagnose_projective",
            "selfcal._tracks_file",
            "selfcal._ckernels",
            "selfcal.images.*",
            "selfcal",
            "selfcal.geometry",
            "selfcal.kernels",
        ),
    ),
    ("tiers", ("selfcal.precise.*", "selfcal.exact.*")),
    ("experiments", ("selfcal.audit.*", "selfcal.beyond.*", "selfcal.testing.*")),
    ("cli", ("selfcal._cli", "selfcal._export", "selfcal.__main__")),
)
#: The image pipeline in the order of its data (points -> two-view geometry -> projective
#: reconstruction -> linear steps -> bundle adjustment -> covariance -> entry point): a module
#: imports only modules of :mod:`selfcal.images` listed before it.
IMAGE_PIPELINE: tuple[str, ...] = (
    "selfcal.images._twoview",
    "selfcal.images._reconstruct",
    "selfcal.images._scales",
    "selfcal.images._linear",
    "selfcal.images._quadric",
    "selfcal.images._refine",
    "selfcal.images._metric",
    "selfcal.images._tracks",
    "selfcal.images._priors",
    "selfcal.images._route",
    "selfcal.images._schur",
    "selfcal.images._schur_root",
    "selfcal.images._levenberg",
    "selfcal.images._bundle",
    "selfcal.images._bundle_covariance",
    "selfcal.images._bundle_reference",
    "selfcal.images._tangents",
    "selfcal.images._covariance",
    "selfcal.images._calibration",
    "selfcal.images._calibrate_tracks",
    "selfcal.images._calibrate",
    "selfcal.images",
)
#: What the ground floor may import besides itself (the brief list of the layout).
GROUND_MAY_IMPORT = ("generated", "ground")
#: What the shipped captures may import besides themselves: the ground floor, or nothing of
#: selfcal (they are data and their readers, below every computation that may use them).
DATASETS_MAY_IMPORT = ("ground", "datasets")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES: dict[str, Path] = {
    _module_name(p): p for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))
}
#: The modules on selfcal's floors.
FLOORED = sorted(m for m in MODULES if m == "selfcal" or m.startswith("selfcal."))
#: The derivations: what every printer prints from. They import no printer.
DERIVATIONS = ("symbolic.derivation", "symbolic.jacobians")


def _floor_of(module: str) -> int:
    for level, (_, patterns) in enumerate(FLOORS):
        for pattern in patterns:
            if pattern.endswith(".*"):
                package = pattern[:-2]
                if module == package or module.startswith(package + "."):
                    return level
            elif module == pattern:
                return level
    raise AssertionError(f"{module} is on no floor: add it to FLOORS in tests/test_layout.py")


def _imports(module: str, source: str | None = None) -> set[str]:
    """The selfcal and symbolic modules ``module`` imports, at module level or inside a
    function (a ``from P import n`` of a submodule n is P.n); ``source`` stands in for the
    module's text."""
    if source is None:
        source = MODULES[module].read_text(encoding="utf-8")
    tree = ast.parse(source)
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{module}: relative import"
            base = node.module or ""
            names = [
                f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base
                for alias in node.names
            ]
        else:
            continue
        for name in names:
            if name.split(".")[0] in PACKAGES:
                # "import selfcal.a.b" names selfcal.a.b; keep the longest known module
                while name not in MODULES:
                    name = name.rsplit(".", 1)[0]
                if name != module:
                    out.add(name)
    return out


GRAPH: dict[str, set[str]] = {module: _imports(module) for module in MODULES}


def _floored(names: set[str]) -> set[str]:
    return {name for name in names if name in FLOORED}


def test_every_module_is_on_a_floor():
    for module in FLOORED:
        _floor_of(module)


def test_the_ground_floor_imports_only_the_ground_floor_and_generated_code():
    allowed = {level for level, (name, _) in enumerate(FLOORS) if name in GROUND_MAY_IMPORT}
    ground = next(level for level, (name, _) in enumerate(FLOORS) if name == "ground")
    for module in FLOORED:
        if _floor_of(module) != ground:
            continue
        wrong = sorted(name for name in _floored(GRAPH[module]) if _floor_of(name) not in allowed)
        assert not wrong, f"{module} (ground floor) imports {wrong}"


def test_the_datasets_import_only_the_ground_floor_or_nothing_of_selfcal():
    allowed = {level for level, (name, _) in enumerate(FLOORS) if name in DATASETS_MAY_IMPORT}
    datasets = next(level for level, (name, _) in enumerate(FLOORS) if name == "datasets")
    modules = [module for module in FLOORED if _floor_of(module) == datasets]
    assert "selfcal.datasets._load" in modules
    for module in modules:
        wrong = sorted(name for name in _floored(GRAPH[module]) if _floor_of(name) not in allowed)
        assert not wrong, f"{module} (datasets) imports {wrong}"


@pytest.mark.parametrize("module", FLOORED)
def test_no_module_imports_from_a_higher_floor(module):
    level = _floor_of(module)
    higher = sorted(
        f"{name} ({FLOORS[_floor_of(name)][0]})"
        for name in _floored(GRAPH[module])
        if _floor_of(name) > level
    )
    assert not higher, f"{module} ({FLOORS[level][0]}) imports from a higher floor: {higher}"


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (as a path that returns to its start), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_image_pipeline_imports_only_its_earlier_steps():
    listed = set(IMAGE_PIPELINE)
    in_package = sorted(m for m in MODULES if m == "selfcal.images" or m.startswith("selfcal.images."))
    assert sorted(listed) == in_package, "list every module of selfcal.images in IMAGE_PIPELINE"
    for position, module in enumerate(IMAGE_PIPELINE):
        later = sorted(set(IMAGE_PIPELINE[position:]) & GRAPH[module])
        assert not later, f"{module} imports a later step of the image pipeline: {later}"


def test_there_are_no_import_circles():
    assert _cycle(GRAPH) is None, " -> ".join(_cycle(GRAPH) or [])


def _symbolic(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The graph among symbolic's own modules."""
    inside = {m for m in graph if m.startswith("symbolic")}
    return {m: graph[m] & inside for m in inside}


def test_symbolic_has_no_import_circle_also_through_function_level_imports():
    assert _cycle(_symbolic(GRAPH)) is None, " -> ".join(_cycle(_symbolic(GRAPH)) or [])


def test_the_derivations_import_no_printer():
    for module in DERIVATIONS:
        imported = {m for m in GRAPH[module] if m.startswith("symbolic")}
        assert imported <= set(DERIVATIONS), f"{module} imports {sorted(imported)}"


def test_every_printer_reads_the_derivations_through_the_printing_layer():
    printers = [m for m in MODULES if m.startswith("symbolic.codegen")]
    assert "symbolic.codegen_c" in printers and "symbolic.codegen_xp" in printers
    for module in printers:
        assert "symbolic._printing" in GRAPH[module], module
        assert "symbolic.jacobians" not in GRAPH[module], module


def test_the_symbolic_checks_see_function_level_imports_and_a_planted_circle():
    """Control: a function-level import is an edge, and the tie the printing layer replaced
    (jacobians taking codegen's NumPy printer inside a function) is a circle again."""
    assert "symbolic.appendix_audit" in GRAPH["symbolic.kernel_readme"]  # inside a function
    assert "symbolic.codegen" in GRAPH["symbolic"]  # inside a function of the package face
    lazy = "def render():\n    from symbolic.codegen import RUNTIME, _kernel\n    return RUNTIME\n"
    planted = {**GRAPH, "symbolic.jacobians": _imports("symbolic.jacobians", lazy)}
    assert planted["symbolic.jacobians"] == {"symbolic.codegen"}
    circle = _cycle(_symbolic(planted))
    assert circle is not None and "symbolic.jacobians" in circle and "symbolic.codegen" in circle
    assert _cycle(planted) is not None


def test_the_checks_see_a_planted_upward_import_and_a_planted_circle():
    """Control: the checks are not vacuous."""
    assert "selfcal.precise._mp" in GRAPH["selfcal.precise._ladder"]
    assert "selfcal._validation" in GRAPH["selfcal._linalg"]
    planted = {**GRAPH, "selfcal._linalg": GRAPH["selfcal._linalg"] | {"selfcal.precise._mp"}}
    assert _floor_of("selfcal.precise._mp") > _floor_of("selfcal._linalg")
    circle = _cycle(planted)
    assert circle is not None and "selfcal._linalg" in circle
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert _cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]
