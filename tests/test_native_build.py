"""The native kernel vectorizes for AVX2 and AVX-512 (and NEON): gcc's vectorizer report, compile only.

``discus_jax/native/kernel.c`` is compiled as :mod:`discus_jax.native.build` compiles it
(:func:`~discus_jax.native.build.compile_command`, the first of its
:data:`~discus_jax.native.build.FLAG_SETS` that compiles, float32) for a CPU other than this
one: ``-march=haswell`` (AVX2) and ``-march=skylake-avx512`` in place of ``-march=native``, and,
where a cross gcc for AArch64 is installed (``aarch64-linux-gnu-gcc``), for ARMv8 (NEON). No
such CPU is needed. With ``-fopt-info-vec-optimized -fopt-info-vec-missed`` gcc reports every
loop it vectorized or could not. Each step variant is one ``STEP_VARIANT(...)`` line of the
source, and gcc reports the variant's lane loops on that line: every loop reported there must
be vectorized, none missed, and there must be at least one (with hysteresis three: the step,
the new flow state and the landing test). The split of the lanes whose flow state flips is
scalar by design (``SPLIT_VARIANT`` lines, not checked here: see kernel.c). Skipped where the
compiler is missing (gcc only: the report is gcc's).

The float64 kernel is not checked: it calls libm's ``atan2`` and ``sin``, which gcc does not
vectorize without ``-ffast-math`` (which the kernel never takes).
"""

from __future__ import annotations

import functools
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from discus_jax.native import build

#: the nine step variants (vacuum; uniform / non-uniform AoA grid x linear / spline x hysteresis)
VARIANTS = tuple(["step_vacuum"] + [f"step_{g}_{i}{h}" for g in ("u", "n") for i in ("lin", "spl") for h in ("", "_h")])
REPORT = re.compile(r"kernel\.c:(\d+):\d+: (optimized: loop vectorized|missed: couldn't vectorize loop)")


def variant_lines(source) -> dict[str, int]:
    """Line of each ``STEP_VARIANT(name, ...)`` in ``source``."""
    lines = {}
    for n, text in enumerate(source.read_text().splitlines(), 1):
        m = re.match(r"STEP_VARIANT\((step_\w+),", text)
        if m:
            lines[m.group(1)] = n
    return lines


def gcc_for(cc: str, machine_prefix: str) -> str | None:
    """``cc``'s path if it is a gcc whose target starts with ``machine_prefix``, else None."""
    path = shutil.which(cc)
    if path is None:
        return None
    try:
        ver = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30).stdout
        target = subprocess.run([path, "-dumpmachine"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    if "clang" in ver.lower() or "Free Software Foundation" not in ver:
        return None
    return path if target.startswith(machine_prefix) else None


@functools.cache
def vectorizer_report(cc: str, march: str | None) -> tuple[tuple[str, ...], str]:
    """Compile kernel.c (float32) with the first flag set of build.FLAG_SETS that this compiler
    takes, ``-march=native`` replaced by ``-march={march}`` (or kept where ``march`` is None);
    the flags and gcc's vectorizer report (one compilation per compiler and target for the
    forward and the tangent checks)."""
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "kernel.so"
        for fs in build.FLAG_SETS:
            flags = tuple(f"-march={march}" if (f == build.NATIVE_ARCH and march) else f for f in fs)
            cmd = build.compile_command(flags, out, cc=cc) + ["-fopt-info-vec-optimized", "-fopt-info-vec-missed"]
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
            if r.returncode == 0:
                return flags, r.stderr + r.stdout
            failures.append(f"{' '.join(flags)}: {r.stderr.strip().splitlines()[-1:] or r.returncode}")
    pytest.fail(f"{cc}: no flag set compiles kernel.c: {failures}")


def check_variants(report: str, what: str) -> None:
    lines = variant_lines(build.SOURCE)
    assert set(VARIANTS) <= set(lines), f"kernel.c lacks step variants {set(VARIANTS) - set(lines)}"
    counts = {n: [0, 0] for n in lines.values()}
    for m in REPORT.finditer(report):
        line = int(m.group(1))
        if line in counts:
            counts[line][0 if m.group(2).startswith("optimized") else 1] += 1
    bad = []
    for name in VARIANTS:
        vec, missed = counts[lines[name]]
        need = 3 if name.endswith("_h") else 1
        if missed or vec < need:
            bad.append(f"{name} (kernel.c:{lines[name]}): {vec} loops vectorized (at least {need}), {missed} not")
    assert not bad, f"{what}: step variants whose lane loops do not all vectorize:\n  " + "\n  ".join(bad)


@pytest.mark.parametrize("march", ["haswell", "skylake-avx512"])
def test_every_step_variant_vectorizes_on_x86(march):
    """AVX2 (haswell) and AVX-512 (skylake-avx512), build.py's flags for gcc on x86."""
    cc = gcc_for("gcc", "x86_64") or gcc_for("gcc", "i686")
    if cc is None:
        pytest.skip("no gcc for x86 on this machine")
    flags, report = vectorizer_report(cc, march)
    assert f"-march={march}" in flags
    check_variants(report, f"gcc {' '.join(flags)}")


def test_every_step_variant_vectorizes_on_aarch64():
    """NEON: an AArch64 cross gcc takes build.py's portable flag set (-O3 and the value-safe flags)."""
    cc = gcc_for("aarch64-linux-gnu-gcc", "aarch64")
    if cc is None:
        pytest.skip("no AArch64 cross gcc (aarch64-linux-gnu-gcc) on this machine")
    flags, report = vectorizer_report(cc, None)
    check_variants(report, f"{cc} {' '.join(flags)}")


#: the tangent kernel's lane loops (issue 23; no hysteresis), each a macro line of kernel.c with the loops gcc
#: must vectorize on it: a tangent step variant's forward step and zmin record (vacuum: gcc folds one away),
#: its recording pass (RPASS_VARIANT), and the tangent passes (TPASS_VARIANT: for each direction, the loop over
#: the lanes in its two versions, with and without the curve's tangent, and the flag's loop that picks one).
#: The scan variants loop over the nodes (scalar, as their forward steps) and are not listed.
TANGENT_LOOPS = {
    "TSTEP": {"tstep_vacuum": 1, **{f"tstep_{g}_{i}": 2 for g in ("u", "n") for i in ("lin", "spl")}},
    "RPASS": {"rpass_vacuum": 1, **{f"rpass_{g}_{i}": 1 for g in ("u", "n") for i in ("lin", "spl")}},
    "TPASS": {"tpass_vacuum": 3, "tpass_lin": 3, "tpass_spl": 3},
}
#: gcc reports the loop over the directions around a tangent pass's lane loop as missed (an outer loop: its
#: body, the lane loop, is what vectorizes); nothing else on these lines may be missed
MISSED_ALLOWED = {"TSTEP": 0, "RPASS": 0, "TPASS": 1}


def check_tangent_variants(report: str, what: str) -> None:
    """Every tangent lane loop vectorized: on each ``TSTEP_VARIANT``, ``RPASS_VARIANT`` and ``TPASS_VARIANT``
    line of :data:`TANGENT_LOOPS` at least its count of loops vectorized and at most
    :data:`MISSED_ALLOWED` missed. (Before the record became a restrict parameter of its own pass, gcc kept
    the recording loop scalar while this test allowed one missed loop per step variant: it did not fail.)"""
    src = build.SOURCE.read_text().splitlines()
    counts: dict[int, list[int]] = {}
    for m in REPORT.finditer(report):
        c = counts.setdefault(int(m.group(1)), [0, 0])
        c[0 if m.group(2).startswith("optimized") else 1] += 1
    bad = []
    for kind, need_by_name in TANGENT_LOOPS.items():
        pat = re.compile(rf"{kind}_VARIANT\((\w+),")
        lines = {m.group(1): n for n, t in enumerate(src, 1) if (m := pat.match(t))}
        assert set(need_by_name) <= set(lines), f"kernel.c lacks {kind} variants {set(need_by_name) - set(lines)}"
        for name, need in need_by_name.items():
            vec, missed = counts.get(lines[name], [0, 0])
            if vec < need or missed > MISSED_ALLOWED[kind]:
                bad.append(f"{name} (kernel.c:{lines[name]}): {vec} loops vectorized (at least {need}), {missed} not")
    assert not bad, f"{what}: tangent lane loops that do not vectorize:\n  " + "\n  ".join(bad)


@pytest.mark.parametrize("march", ["haswell", "skylake-avx512"])
def test_every_tangent_step_vectorizes_on_x86(march):
    """The tangent kernel (issue 23) for AVX2 and AVX-512: its step, recording and tangent lane loops."""
    cc = gcc_for("gcc", "x86_64") or gcc_for("gcc", "i686")
    if cc is None:
        pytest.skip("no gcc for x86 on this machine")
    flags, report = vectorizer_report(cc, march)
    check_tangent_variants(report, f"gcc {' '.join(flags)}")
