"""Build and load the native kernel (``kernel.c``) at first use.

The source is compiled with the system C compiler (``$CC``, else ``cc``) into a per-user
cache directory (``$DISCUS_JAX_CACHE``, else ``$XDG_CACHE_HOME/discus_jax``, else
``~/.cache/discus_jax``), in a file named by the hash of the source, the compiler, its
version and the flags, and loaded with :mod:`ctypes`. Flag sets (:data:`FLAG_SETS`) are
tried in order, the first that compiles wins:

1. ``-O3 -march=native -mtune-ctrl=use_gather -mprefer-vector-width=512`` (gcc on x86:
   gathers for the per-throw table reads, which gcc's tuning for recent Intel cores turns
   off, and 512-bit vectors where the CPU has AVX-512);
2. ``-O3 -march=native`` (clang; gcc on ARM);
3. ``-O3`` (any gcc or clang: the portable build, e.g. NEON on AArch64, SSE2 on x86-64);

the first three with :data:`VALUE_SAFE`, flags that change no result, only what the
compiler may assume about the floating-point environment:

* ``-fno-math-errno``: libm calls need not set ``errno`` (lets ``sqrt`` be one instruction
  and vectorize);
* ``-fno-trapping-math``: no floating-point operation traps, so an operation may be
  evaluated where the source evaluates it only conditionally and its result discarded.
  This is what lets gcc if-convert the lane loops (both arms of a select computed, one
  kept) on AVX2 and NEON, which have no masked arithmetic; AVX-512's masking hid its
  absence. The kernel never reads the floating-point status flags, and the default (all
  exceptions masked) environment gives the same values either way.

4. ``-O3`` alone (a compiler that refuses the above).

Never ``-ffast-math`` or any of its parts that change values (``-fassociative-math``,
``-freciprocal-math``, ``-ffinite-math-only``, ``-fno-signed-zeros``): the kernel relies
on IEEE evaluation order (Kahan sums). The compilers' default contraction of a product and a
sum into one fused multiply-add (gcc: ``-ffp-contract=fast``, clang: ``on``) is kept: a build
for a CPU with FMA (``-march=native`` on AVX2, AVX-512 or ARMv8) and one without (plain
``-O3`` on x86-64) differ in the last bits, as they always have. ``benchmarks/kernel_bits.py``
checks bit for bit that a build gives what another (e.g. an earlier commit's) gives;
``tests/test_native_build.py`` that every step variant's lane loops vectorize for AVX2,
AVX-512 and NEON with these flags.
A missing compiler or a failed build raises :class:`NativeUnavailable` with the reason.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

__all__ = [
    "NativeUnavailable",
    "COMPILER",
    "FLAG_SETS",
    "VALUE_SAFE",
    "NATIVE_ARCH",
    "cache_dir",
    "compiler_version",
    "compile_command",
    "compile_library",
    "load",
]

SOURCE = Path(__file__).with_name("kernel.c")
#: The compiler command (``$CC`` or ``cc``); tests replace it to simulate a machine without one.
COMPILER = os.environ.get("CC", "cc")
#: Flags that keep every result bit for bit (see the module docstring).
VALUE_SAFE: tuple[str, ...] = ("-fno-math-errno", "-fno-trapping-math")
#: The flag that targets the building machine's CPU (replaced by ``-march=CPU`` to build for another).
NATIVE_ARCH = "-march=native"
FLAG_SETS: tuple[tuple[str, ...], ...] = (
    ("-O3", NATIVE_ARCH, "-mtune-ctrl=use_gather", "-mprefer-vector-width=512", *VALUE_SAFE),
    ("-O3", NATIVE_ARCH, *VALUE_SAFE),
    ("-O3", *VALUE_SAFE),
    ("-O3",),
)
#: Flags every build has (a shared library, POSIX threads); not part of the returned flags.
_COMMON = ("-fPIC", "-shared", "-pthread")
#: Precision -> (preprocessor flags, symbol suffix).
_PRECISION = {"float32": ((), "_f32"), "float64": (("-DDISCUS_DOUBLE",), "_f64")}

_lock = threading.Lock()
_loaded: dict[str, tuple[ctypes.CDLL, tuple[str, ...]]] = {}


class NativeUnavailable(RuntimeError):
    """The native kernel cannot be built or loaded on this machine (the message says why)."""


def cache_dir() -> Path:
    """Where compiled kernels are kept (created on demand)."""
    env = os.environ.get("DISCUS_JAX_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "discus_jax"


def _compiler_id(cc: str) -> str:
    path = shutil.which(cc)
    if path is None:
        raise NativeUnavailable(f"no C compiler: {cc!r} was not found on PATH (set $CC to one)")
    try:
        ver = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError) as e:
        raise NativeUnavailable(f"C compiler {path} cannot be run: {e}") from None
    return f"{path}\n{ver}"


def compiler_version(cc: str | None = None) -> str:
    """The first line of ``cc --version`` (default :data:`COMPILER`). Raises :class:`NativeUnavailable`."""
    return _compiler_id(cc or COMPILER).splitlines()[1].strip()


def compile_command(
    flags: tuple[str, ...], out: str | Path, *, source: str | Path = SOURCE, cc: str | None = None
) -> list[str]:
    """The compiler command line that builds ``source`` with ``flags`` (a flag set plus a
    precision's defines, as :func:`load` returns them) into the shared library ``out``."""
    return [cc or COMPILER, *flags, *_COMMON, "-o", str(out), str(source), "-lm"]


def _compile(cc: str, flags: tuple[str, ...], out: Path, source: Path) -> str | None:
    """Compile to ``out`` (atomically); return None on success, else the compiler's message."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
        os.close(fd)
    except OSError as e:
        return f"cache directory {out.parent} is not writable ({e}); set $DISCUS_JAX_CACHE"
    try:
        r = subprocess.run(
            compile_command(flags, tmp, source=source, cc=cc), capture_output=True, text=True, timeout=300
        )
        if r.returncode != 0:
            return (r.stderr or r.stdout).strip()[-2000:] or f"exit status {r.returncode}"
        os.replace(tmp, out)
        return None
    except (OSError, subprocess.SubprocessError) as e:
        return str(e)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def compile_library(
    precision: str = "float32",
    flag_sets: tuple[tuple[str, ...], ...] = FLAG_SETS,
    *,
    source: str | Path = SOURCE,
    cc: str | None = None,
) -> tuple[ctypes.CDLL, tuple[str, ...]]:
    """Build (or take from the cache) and load ``source`` for ``precision`` with the first of
    ``flag_sets`` that compiles; the library and its flags (the set plus the precision's
    defines). Not memoized: :func:`load` is the package's entry point; this one also builds
    other flags or sources (benchmarks, tests). Raises :class:`NativeUnavailable`."""
    if precision not in _PRECISION:
        raise NativeUnavailable(f"precision {precision!r}: the native kernel has float32 and float64")
    defines, suffix = _PRECISION[precision]
    cc = cc or COMPILER
    ident = _compiler_id(cc)
    source = Path(source)
    src = source.read_bytes()
    errors = []
    for fs in flag_sets:
        flags = (*fs, *defines)
        key = hashlib.sha256(b"\0".join([src, ident.encode(), " ".join(flags + _COMMON).encode()])).hexdigest()
        so = cache_dir() / f"discus_kernel_{precision}_{key[:20]}.so"
        if not so.exists():
            err = _compile(cc, flags, so, source)
            if err is not None:
                errors.append(f"{' '.join(flags)}: {err.splitlines()[-1] if err else err}")
                continue
        try:
            lib = ctypes.CDLL(str(so))
        except OSError as e:
            errors.append(f"{so}: cannot be loaded ({e})")
            continue
        _declare(lib, suffix)
        return lib, flags
    raise NativeUnavailable("the native kernel did not build: " + "; ".join(errors))


def load(precision: str = "float32") -> tuple[ctypes.CDLL, tuple[str, ...]]:
    """The loaded kernel library for ``precision`` (``"float32"`` | ``"float64"``) and the
    flags it was built with; builds it on first use. Raises :class:`NativeUnavailable`."""
    if precision not in _PRECISION:
        raise NativeUnavailable(f"precision {precision!r}: the native kernel has float32 and float64")
    with _lock:
        if precision not in _loaded:
            _loaded[precision] = compile_library(precision)
        return _loaded[precision]


def _declare(lib: ctypes.CDLL, suffix: str) -> None:
    real = ctypes.c_double if suffix == "_f64" else ctypes.c_float
    p = ctypes.c_void_p
    i = ctypes.c_int
    fn = getattr(lib, "discus_simulate" + suffix)
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_int64, i, p, p, p, p, p, i, i, i, i, i, real, real, real, real, real, p, p]
    lanes = getattr(lib, "discus_lanes" + suffix)
    lanes.restype = ctypes.c_int
    lanes.argtypes = []
    cells = getattr(lib, "discus_grid_cells" + suffix, None)  # absent from kernels before issue 22
    if cells is not None:
        cells.restype = ctypes.c_int
        cells.argtypes = [p, i]
    tangents = getattr(lib, "discus_tangents" + suffix, None)  # absent from kernels before issue 23
    if tangents is not None:
        tangents.restype = ctypes.c_int
        tangents.argtypes = [ctypes.c_int64, i, p, p, p, p, p, i, i, i, i, i, real, real, real, real, real, i, p, p, p]
        tangents.argtypes += [p, p, p]
        dirs = getattr(lib, "discus_tangent_dirs" + suffix)
        dirs.restype = ctypes.c_int
        dirs.argtypes = []
