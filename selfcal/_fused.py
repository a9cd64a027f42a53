"""The fused Monte Carlo chain in C: per trial, the coefficient blocks of A(s) and B(s') (paper
eq. (2), (4), appendix), the row normalisation (remark 3) and the singular values by
preconditioned one-sided Jacobi (Drmac and Veselic 2008; accurate in the sense of Demmel and
Veselic 1992), many trials side by side in SIMD lanes.

The source, ``selfcal/_generated_chain/chain.c``, is printed by :mod:`symbolic.codegen_chain`
from the SymPy derivation; it is compiled with the system C compiler ``cc`` on first use into
a per-user cache (``SELFCAL_CACHE_DIR``, else ``$XDG_CACHE_HOME/selfcal``, else
``~/.cache/selfcal``) and loaded through cffi. The build is chosen at run time for the CPU
(x86-64: the AVX-512, AVX2 or baseline SSE2 level the CPU has; other machines: the
compiler's default target); every level gives the same bits, since the source does only
correctly rounded IEEE operations with contraction off. Without ``cc`` or cffi,
:func:`fused_chain` raises :class:`FusedChainUnavailable`, and ``backend="auto"`` of
:func:`selfcal.monte_carlo` takes the NumPy path.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from selfcal import _generated_chain as chain
from selfcal._validation import as_array

__all__ = [
    "BACKENDS",
    "BACKEND_ENV",
    "CACHE_ENV",
    "CHAIN_FLAGS",
    "LEVELS",
    "FusedChain",
    "FusedChainUnavailable",
    "available_levels",
    "build_chain",
    "fused_chain",
    "resolve_backend",
]

#: The Monte Carlo backends: ``"c"`` the fused chain, ``"numpy"`` the reference pipeline
#: (generated NumPy kernels, row normalisation, LAPACK's SVD), ``"auto"`` C where it can be
#: built, else NumPy.
BACKENDS = ("auto", "c", "numpy")
#: Environment variable giving the backend when a call does not.
BACKEND_ENV = "SELFCAL_BACKEND"
#: Environment variable naming the folder of the compiled chain.
CACHE_ENV = "SELFCAL_CACHE_DIR"

#: ISO C99 with the GCC / Clang vector extension (an extension of both compilers in every
#: mode), optimised; no contraction of a * b + c into one rounding (the bits would depend on
#: the CPU); -fno-math-errno and -fno-trapping-math let sqrt and the selects become SIMD
#: instructions and change no value. -fno-ipa-cp-clone: the clones GCC makes for constant
#: arguments took 8 of the 9 s of a build and no time off a run (measured on the 2-core
#: machine). No -Werror: a new compiler's new warning must not turn the chain off
#: (tests/test_fused.py compiles the source with every warning an error).
CHAIN_FLAGS = (
    "-std=c99",
    "-O3",
    "-fno-ipa-cp-clone",
    "-ffp-contract=off",
    "-fno-math-errno",
    "-fno-trapping-math",
)
#: What x86-64-v3 needs (LZCNT is "abm" in /proc/cpuinfo).
_V3 = frozenset({"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"})
#: x86-64 levels, widest first: (name, compiler flags, the /proc/cpuinfo flags the level needs).
LEVELS: tuple[tuple[str, tuple[str, ...], frozenset[str]], ...] = (
    (
        "x86-64-v4",
        ("-march=x86-64-v4", "-mtune=generic"),
        _V3 | {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"},
    ),
    ("x86-64-v3", ("-march=x86-64-v3", "-mtune=generic"), _V3),
)
#: The level every compiler of the machine's architecture targets by default.
BASELINE = "baseline"


class FusedChainUnavailable(RuntimeError):
    """No C compiler, no cffi, or the chain does not build here."""


def _compiler() -> str:
    cc = shutil.which("cc")
    if cc is None:
        raise FusedChainUnavailable("no system C compiler `cc` on PATH")
    return cc


def _cpu_flags() -> frozenset[str]:
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.partition(":")[2].split())
    return frozenset()


def available_levels() -> list[str]:
    """The builds this CPU can run, widest first, ending with ``"baseline"``."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return [BASELINE]
    flags = _cpu_flags()
    return [name for name, _, needs in LEVELS if needs <= flags] + [BASELINE]


def _level_flags(level: str) -> tuple[str, ...]:
    if level == BASELINE:
        return ()
    for name, flags, _ in LEVELS:
        if name == level:
            return flags
    raise ValueError(f"level: expected one of {[n for n, _, _ in LEVELS] + [BASELINE]} but got {level!r}")


def _source() -> str:
    return resources.files(chain).joinpath(chain.SOURCE_NAME).read_text(encoding="utf-8")


def _cache_dir() -> Path:
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "selfcal"


@dataclass(frozen=True)
class FusedChain:
    """The compiled chain: a cffi ``FFI``, the loaded library, its level and its group width."""

    ffi: Any
    lib: Any
    level: str
    lanes: int
    path: Path

    def _buffer(self, array: NDArray[Any]) -> Any:
        kind = "int[]" if array.dtype == np.intc else "double[]"
        return self.ffi.from_buffer(kind, array)

    def kruppa(
        self,
        F: NDArray[np.float64],
        e: NDArray[np.float64],
        s: NDArray[np.float64],
        *,
        normalize: bool,
        full: bool,
        fixed: int | None,
        pure_translation_tol: float,
    ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None, NDArray[np.intc]]:
        """Singular values of A(s) for trials ``F`` (n, m, 3, 3), ``e`` (n, m, 3), ``s``
        (n, m): ``(n, 6)`` descending when ``full``, ``(n, 5)`` of A without column ``fixed``
        when given, and the per-trial status (0: computed; else ``STATUS`` of
        :mod:`selfcal._generated_chain`)."""
        F = np.ascontiguousarray(F, dtype=np.float64)
        n, m = F.shape[:2]
        e = np.ascontiguousarray(np.broadcast_to(e, (n, m, 3)), dtype=np.float64)
        s = np.ascontiguousarray(np.broadcast_to(s, (n, m)), dtype=np.float64)
        sv, sv_fixed, status = self._outputs(n, 6, full, fixed)
        if n:
            self.lib.selfcal_chain_kruppa(
                n, m, self._buffer(F), self._buffer(e), self._buffer(s), int(normalize),
                -1 if fixed is None else int(fixed), float(pure_translation_tol),
                self._out(sv), self._out(sv_fixed), self._buffer(status),
            )
        return sv, sv_fixed, status

    def quadric(
        self,
        P: NDArray[np.float64],
        s: NDArray[np.float64],
        *,
        normalize: bool,
        full: bool,
        fixed: int | None,
    ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None, NDArray[np.intc]]:
        """Singular values of B(s') for trials ``P`` (n, m, 3, 4), ``s`` (n, m); as
        :meth:`kruppa`, with 10 and 9 columns."""
        P = np.ascontiguousarray(P, dtype=np.float64)
        n, m = P.shape[:2]
        s = np.ascontiguousarray(np.broadcast_to(s, (n, m)), dtype=np.float64)
        sv, sv_fixed, status = self._outputs(n, 10, full, fixed)
        if n:
            self.lib.selfcal_chain_quadric(
                n, m, self._buffer(P), self._buffer(s), int(normalize),
                -1 if fixed is None else int(fixed), self._out(sv), self._out(sv_fixed),
                self._buffer(status),
            )
        return sv, sv_fixed, status

    def singular_values(
        self, M: Any
    ) -> tuple[NDArray[np.float64], NDArray[np.intc], NDArray[np.intc]]:
        """The chain's singular values of float64 matrices ``M`` (..., r, c), ``r >= c``,
        ``2 <= c <= MAX_COLS``, taken as they are (no normalisation): descending (..., c), the
        status and the Jacobi sweeps of each matrix's group (..., ).

        Raises
        ------
        ValueError
            On non-finite entries, or a shape the chain does not take.
        """
        M = as_array(M, "M", (None, None), allow_object=False)
        rows, cols = M.shape[-2:]
        if not (2 <= cols <= chain.MAX_COLS and rows >= cols):
            raise ValueError(
                f"M: expected matrices (..., r, c) with r >= c and 2 <= c <= {chain.MAX_COLS}"
                f" but got shape {M.shape}"
            )
        lead = M.shape[:-2]
        n = int(np.prod(lead, dtype=int))
        flat = np.ascontiguousarray(M.reshape(n, rows, cols))
        sv = np.empty((n, cols))
        status = np.zeros(n, dtype=np.intc)
        sweeps = np.zeros(n, dtype=np.intc)
        if n:
            self.lib.selfcal_chain_singular_values(
                n, rows, cols, self._buffer(flat), self._buffer(sv), self._buffer(status),
                self._buffer(sweeps),
            )
        return sv.reshape(*lead, cols), status.reshape(lead), sweeps.reshape(lead)

    def svd(
        self, M: Any, *, compute_u: bool = True
    ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64], NDArray[np.float64], NDArray[np.intc]]:
        """The chain's thin SVD ``M = U diag(s) Vt`` of float64 matrices ``M`` (..., r, c),
        ``r >= c``, ``2 <= c <= MAX_COLS``: U (..., r, c) (None unless ``compute_u``; a zero
        column for a zero singular value), s (..., c) descending, Vt (..., c, c), and the
        status of each matrix (0: computed; else ``STATUS`` of :mod:`selfcal._generated_chain`:
        a non-finite entry is flagged, not refused). The singular values are those of
        :meth:`singular_values` bit for bit.

        Raises
        ------
        ValueError
            On a shape the chain does not take.
        """
        M = np.asarray(M, dtype=np.float64)
        if M.ndim < 2 or not (2 <= M.shape[-1] <= chain.MAX_COLS and M.shape[-2] >= M.shape[-1]):
            raise ValueError(
                f"M: expected matrices (..., r, c) with r >= c and 2 <= c <= {chain.MAX_COLS}"
                f" but got shape {M.shape}"
            )
        rows, cols = M.shape[-2:]
        lead = M.shape[:-2]
        n = M.size // (rows * cols)
        flat = np.ascontiguousarray(M.reshape(n, rows, cols))
        s = np.empty((n, cols))
        Vt = np.empty((n, cols, cols))
        U = np.empty((n, rows, cols)) if compute_u else None
        status = np.zeros(n, dtype=np.intc)
        if n:
            self.lib.selfcal_chain_svd(
                n, rows, cols, self._buffer(flat), self._buffer(s), self._buffer(Vt),
                self._out(U), self._buffer(status), self.ffi.NULL,
            )
        return (
            None if U is None else U.reshape(*lead, rows, cols),
            s.reshape(*lead, cols), Vt.reshape(*lead, cols, cols), status.reshape(lead),
        )

    def scale_free(
        self, v: NDArray[np.float64], L: NDArray[np.float64], R: NDArray[np.float64], *, jacobian: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """The scale-free residuals r (..., m, 6) of the self-calibration equations and, when
        ``jacobian``, their Jacobian J (..., m, 6, c) (:func:`selfcal.images._scales.
        scale_free_residuals`) for v (..., c), L and R (..., m, 6, c) of the same leading shape,
        ``c <= MAX_COLS``.

        Raises
        ------
        ValueError
            On shapes that do not match.
        """
        v = np.ascontiguousarray(v, dtype=np.float64)
        L = np.ascontiguousarray(L, dtype=np.float64)
        R = np.ascontiguousarray(R, dtype=np.float64)
        c = v.shape[-1] if v.ndim else 0
        if (v.ndim < 1 or L.ndim != v.ndim + 2 or L.shape != R.shape or L.shape[:-3] != v.shape[:-1]
                or L.shape[-2:] != (6, c) or not 1 <= c <= chain.MAX_COLS):
            raise ValueError(
                f"v, L, R: expected (..., c), (..., m, 6, c) and (..., m, 6, c) with c <="
                f" {chain.MAX_COLS} but got shapes {v.shape}, {L.shape} and {R.shape}"
            )
        n, m = int(np.prod(v.shape[:-1], dtype=int)), L.shape[-3]
        r = np.empty(L.shape[:-1])
        J = np.empty(L.shape) if jacobian else None
        if n and m:
            self.lib.selfcal_chain_scale_free(
                n, m, c, self._buffer(v), self._buffer(L), self._buffer(R), self._buffer(r), self._out(J),
            )
        return r, J

    @staticmethod
    def _outputs(
        n: int, cols: int, full: bool, fixed: int | None
    ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None, NDArray[np.intc]]:
        sv = np.empty((n, cols)) if full else None
        sv_fixed = np.empty((n, cols - 1)) if fixed is not None else None
        return sv, sv_fixed, np.zeros(n, dtype=np.intc)

    def _out(self, array: NDArray[np.float64] | None) -> Any:
        return self.ffi.NULL if array is None else self._buffer(array)


def _compile(cc: str, level: str, source: Path, library: Path) -> None:
    command = [cc, *CHAIN_FLAGS, *_level_flags(level), "-fPIC", "-shared", str(source), "-o",
               str(library), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise FusedChainUnavailable(
            f"cc could not build the fused chain at level {level}: "
            + (done.stderr.strip().splitlines() or [f"exit status {done.returncode}"])[0]
        )


def _compiler_identity(cc: str) -> str:
    done = subprocess.run([cc, "--version"], capture_output=True, text=True, check=False)
    return (done.stdout.strip().splitlines() or ["unknown"])[0]


def build_chain(level: str | None = None, directory: Path | None = None) -> FusedChain:
    """Compile (or take from the cache) and load the chain at ``level`` (default: the widest
    the CPU runs that the compiler takes) in ``directory`` (default: the cache folder; a
    temporary one when that is not writable).

    Raises
    ------
    FusedChainUnavailable
        Without ``cc`` or cffi, or when no level builds.
    """
    try:
        import cffi
    except ImportError as exc:
        raise FusedChainUnavailable("cffi is not installed") from exc
    cc = _compiler()
    levels = [level] if level is not None else available_levels()
    text = _source()
    failures = []
    for name in levels:
        flags = [*CHAIN_FLAGS, *_level_flags(name)]
        key = "\n".join([text, *flags, _compiler_identity(cc), platform.machine()])
        digest = hashlib.sha256(key.encode("utf-8")).hexdigest()[:16]
        try:
            path = _built(cc, name, text, digest, directory)
        except FusedChainUnavailable as error:
            failures.append(str(error))
            continue
        ffi = cffi.FFI()
        ffi.cdef(chain.CDEF)
        lib = ffi.dlopen(str(path))
        return FusedChain(ffi, lib, name, int(lib.selfcal_chain_lanes()), path)
    raise FusedChainUnavailable("; ".join(failures))


def _built(cc: str, level: str, text: str, digest: str, directory: Path | None) -> Path:
    """The shared library of ``level``: from the cache when there, else compiled into it
    (through a temporary name and a rename, so concurrent builds never see half a file)."""
    folder = directory if directory is not None else _cache_dir()
    library = folder / f"chain-{level}-{digest}.so"
    if library.is_file():
        return library
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix=".chain-build-") as work:
            source = Path(work) / chain.SOURCE_NAME
            source.write_text(text, encoding="utf-8")
            staged = Path(work) / library.name
            _compile(cc, level, source, staged)
            os.replace(staged, library)
        return library
    except OSError:
        if directory is not None:
            raise
        # an unwritable cache: a private folder for this process
        return _built(cc, level, text, digest, Path(tempfile.mkdtemp(prefix="selfcal-chain-")))


_LOCK = threading.Lock()
#: The process's one attempt: the chain, or why it could not be built.
_LOADED: list[FusedChain | FusedChainUnavailable] = []


def fused_chain() -> FusedChain:
    """The chain for this CPU, built (or read from the cache) once per process; a failed
    build is not retried.

    Raises
    ------
    FusedChainUnavailable
        Without ``cc`` or cffi, or when it does not build (the reason in the message).
    """
    with _LOCK:
        if not _LOADED:
            try:
                _LOADED.append(build_chain())
            except FusedChainUnavailable as error:
                _LOADED.append(error)
        loaded = _LOADED[0]
    if isinstance(loaded, FusedChainUnavailable):
        raise FusedChainUnavailable(str(loaded))
    return loaded


def resolve_backend(backend: str | None) -> str:
    """``"c"`` or ``"numpy"``: ``backend``, else the environment's :data:`BACKEND_ENV`, else
    ``"auto"`` (C where the chain builds, NumPy otherwise).

    Raises
    ------
    ValueError
        On a name not in :data:`BACKENDS`, and for ``"c"`` when the chain cannot be built here
        (the reason in the message).
    """
    source = "backend"
    if backend is None:
        backend = os.environ.get(BACKEND_ENV) or "auto"
        source = f"{BACKEND_ENV} (environment)"
    if backend not in BACKENDS:
        raise ValueError(f"{source}: expected one of {list(BACKENDS)} but got {backend!r}")
    if backend == "numpy":
        return "numpy"
    if backend == "c":
        try:
            fused_chain()
        except FusedChainUnavailable as error:
            raise ValueError(
                f"{source}: expected a backend that runs here but got 'c', whose fused chain"
                f" cannot be built: {error} (use 'auto' or 'numpy')"
            ) from error
        return "c"
    try:
        fused_chain()
    except FusedChainUnavailable:
        return "numpy"
    return "c"
