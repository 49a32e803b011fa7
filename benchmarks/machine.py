"""Machine facts recorded with every benchmark result (CPU, its vector ISA, cores, versions,
devices, load, and the flags the native kernel was built with)."""

import importlib.metadata as md
import json
import os
import platform
from pathlib import Path

import jax
import numpy as np

#: vector instruction sets, widest first: (name recorded, /proc/cpuinfo flag, NumPy's feature name)
_ISAS = (
    ("avx512f", "avx512f", "AVX512F"),
    ("avx2", "avx2", "AVX2"),
    ("avx", "avx", "AVX"),
    ("sse4.2", "sse4_2", "SSE42"),
    ("sse2", "sse2", "SSE2"),
    ("sve2", "sve2", "SVE2"),
    ("sve", "sve", "SVE"),
    ("neon", "asimd", "ASIMD"),
)
#: the CPU flags recorded beside it (those that matter to the kernel's code generation)
_VECTOR_FLAGS = (
    "sse2",
    "sse4_2",
    "avx",
    "avx2",
    "fma",
    "avx512f",
    "avx512bw",
    "avx512dq",
    "avx512vl",
    "asimd",
    "sve",
    "sve2",
)


def _cpuinfo() -> tuple[dict[str, str], set[str]]:
    """(the first CPU's fields, its feature flags) from /proc/cpuinfo (Linux; x86 ``flags``, ARM ``Features``)."""
    fields: dict[str, str] = {}
    flags: set[str] = set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, val = line.partition(":")
            key = key.strip().lower()
            if not key:
                if fields:
                    break  # the first processor's block only
                continue
            if key in ("flags", "features"):
                flags = set(val.split())
            else:
                fields.setdefault(key, val.strip())
    except OSError:
        pass
    return fields, flags


def vector_isa() -> dict:
    """The CPU's widest vector instruction set (``avx512f`` / ``avx2`` / ... / ``neon``) and its
    vector flags: from /proc/cpuinfo, else from NumPy's runtime CPU detection."""
    _, flags = _cpuinfo()
    if not flags:
        try:
            from numpy._core._multiarray_umath import __cpu_features__ as feats  # NumPy >= 2
        except ImportError:
            feats = {}
        flags = {cpu for _, cpu, npy in _ISAS if feats.get(npy)}
    isa = next((name for name, cpu, _ in _ISAS if cpu in flags), None)
    if isa is None and platform.machine().lower() in ("arm64", "aarch64"):
        isa = "neon"  # AArch64 has it in every implementation
    return {"vector_isa": isa, "cpu_vector_flags": [f for f in _VECTOR_FLAGS if f in flags]}


def native_kernel_info() -> dict:
    """How the native kernel builds here (building it if this process has not): the compiler,
    the flags (:func:`discus_jax.native.build.load`), its lanes; or why it is unavailable."""
    from discus_jax.native import build

    try:
        lib, flags = build.load("float32")
    except build.NativeUnavailable as e:
        return {"unavailable": str(e)}
    return {"compiler": build.compiler_version(), "flags": list(flags), "lanes": int(lib.discus_lanes_f32())}


def machine_info() -> dict:
    cpu, _ = _cpuinfo()
    model = cpu.get("model name")
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = None
    devs = jax.devices()

    def ver(p):
        try:
            return md.version(p)
        except md.PackageNotFoundError:
            return None

    return {
        "host": platform.node(),
        "cpu_model": model or platform.processor(),
        # vendor, family and model number (a VM may name the CPU only as "AMD EPYC": family 25 model 1 is Zen 3)
        "cpu_id": {k: cpu[k] for k in ("vendor_id", "cpu family", "model", "cpu implementer", "cpu part") if k in cpu},
        **vector_isa(),
        "cpu_count": os.cpu_count(),
        "cpu_affinity": affinity,
        "machine": platform.machine(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxlib": ver("jaxlib"),
        "numpy": np.__version__,
        "scipy": ver("scipy"),
        "diffrax": ver("diffrax"),
        "devices": [str(d) for d in devs],
        "device_kind": devs[0].device_kind,
        "platform": devs[0].platform,
        "loadavg_start": list(os.getloadavg()),
        "native_kernel": native_kernel_info(),
    }


def result_tag() -> str:
    """The name a result carries by default: the CPU's vector ISA (``avx2``, ``avx512f``, ``neon``...),
    so that results of machines of other kinds sit side by side instead of replacing each other."""
    return vector_isa()["vector_isa"] or platform.machine() or "cpu"


def write_json(path: Path, res: dict, default=float) -> Path:
    """Write a result dict as indented JSON (creating the folder), and its markdown table beside it
    where ``benchmarks/tables.py`` has one for the kind; return the JSON's path."""
    import tables

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(res, indent=2, default=default) + "\n")
    tables.write(path, json.loads(path.read_text()))
    return path
