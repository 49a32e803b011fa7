"""Markdown tables of the benchmarks' results, written beside their JSON (``NAME.json`` -> ``NAME.md``).

Each measuring script calls :func:`write` at its end; the pages include the tables
(``docs/include.py``). ``python benchmarks/tables.py [JSON ...]`` writes them again from
stored results (default: every result of a known kind under ``benchmarks/results/``) without
measuring anything.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def machine_line(m: dict | None, load=None) -> str:
    """The machine in words: CPU model (vendor, family, model), vector ISA, cores, JAX, and the load."""
    if not m:
        return "machine not recorded"
    cid = m.get("cpu_id") or {}
    ident = ", ".join(f"{k} {v}" for k, v in cid.items() if k != "vendor_id")
    cpu = m.get("cpu_model") or "CPU"
    if ident:
        cpu += f" ({cid.get('vendor_id', '')} {ident})".replace("( ", "(")
    isa = m.get("vector_isa") or "vector ISA not recorded"
    parts = [cpu, isa, f"{m.get('cpu_count', '?')} cores", f"jax {m.get('jax', '?')}"]
    load = load if load is not None else m.get("loadavg_start")
    if load:
        parts.append(f"load {float(load[0]):.1f} at the start")
    return ", ".join(parts)


def _rate(v) -> str:
    return "—" if v is None else f"{v:,.0f}"


def _best(sizes: dict, kind: str) -> tuple[float | None, int | None]:
    """(the highest traj/s of a release set over the batch sizes, that batch)."""
    best = (None, None)
    for b, r in sizes.items():
        t = (r.get(kind) or {}).get("traj_per_s")
        if t is not None and (best[0] is None or t > best[0]):
            best = (t, int(b))
    return best


def throughput(res: dict) -> str:
    """``throughput.py``: trajectories/s per method and release set, errors, ratios."""
    rows = ["| method | trajectories/s near the sweet spot (batch) | GA box (batch) | worst error vs diffrax, sweet / GA [cm] |",
            "|---|---|---|---|"]  # fmt: skip
    names = {"native": "native C kernel (`Native()`)", "inertial": "XLA, default solver (`XLA()`)",
             "inertial-2.5ms": "XLA, fixed 2.5 ms step", "body": "XLA, body-frame RK4 (2 ms)"}  # fmt: skip
    for key, r in res.get("jax", {}).items():
        s, bs = _best(r.get("sizes", {}), "sweet")
        g, bg = _best(r.get("sizes", {}), "ga")
        err = r.get("max_err_m") or {}
        e = f"{100 * err['sweet']:.2f} / {100 * err['ga']:.2f}" if "sweet" in err else "—"
        rows.append(f"| {names.get(key, key)} | {_rate(s)} ({bs}) | {_rate(g)} ({bg}) | {e} |")
    for key, label in (
        ("numpy", "NumPy vectorized RK4, body model, 1 core"),
        ("scipy", "SciPy solve_ivp RK45 per throw"),
    ):
        r = res.get(key)
        if r:
            t, err = r.get("traj_per_s", {}), r.get("max_err_m", {})
            rows.append(
                f"| {label} | {_rate(t.get('sweet'))} | {_rate(t.get('ga'))} | "
                f"{100 * err.get('sweet', float('nan')):.2f} / {100 * err.get('ga', float('nan')):.2f} |"
            )
    ratios = res.get("ratios", {})
    lines = [
        f"{k}: {v['vs_numpy']:,.0f}x NumPy, {v['vs_scipy']:,.0f}x SciPy"
        for k, v in ratios.items()
        if isinstance(v, dict) and "vs_numpy" in v
    ]
    out = "\n".join(rows) + "\n"
    if lines:
        out += "\nRatios in the same run: " + "; ".join(lines) + ".\n"
    cfg = res.get("config", {})
    cmd = "python benchmarks/throughput.py" + (f" --max-batch {max(cfg['sizes'])}" if cfg.get("sizes") else "")
    return out + f"\n`{cmd}` ({cfg.get('dtype', 'float32')}); {machine_line(res.get('machine'))}.\n"


def native(res: dict) -> str:
    """``native.py``: CPU time per throw-step of the native kernel and of XLA, and the ratios."""
    rows = ["| CPU-ns per throw-step | near the sweet spot | GA box |", "|---|---|---|"]
    sets = res.get("sets", {})
    labels = (
        ("native_full", "native kernel, full model"),
        ("xla_full", "XLA, full model"),
        ("native_vacuum", "native kernel, vacuum (the loop alone)"),
        ("xla_vacuum", "XLA, vacuum"),
        ("native_hysteresis", "native kernel, stall hysteresis"),
    )
    for key, label in labels:
        vals = [sets.get(s, {}).get(key, {}).get("cpu_ns_per_step") for s in ("sweet", "ga")]
        if any(v is not None for v in vals):
            rows.append(f"| {label} | " + " | ".join("—" if v is None else f"{v:.1f}" for v in vals) + " |")
    sp = [sets.get(s, {}).get("speedup_full") for s in ("sweet", "ga")]
    out = "\n".join(rows) + "\n"
    if all(v is not None for v in sp):
        out += f"\nNative over XLA, full model: {sp[0]:.1f}x (sweet) and {sp[1]:.1f}x (GA box).\n"
    targets = res.get("cpu_ns_targets")
    if targets:
        out += "\nPer-step targets: " + "; ".join(
            f"{isa} <= {t['limit']:g}: " + (f"{t['measured']:.1f}, {'met' if t.get('met') else 'missed'}" if t.get("measured") is not None else t.get("note", "not measured"))
            for isa, t in targets.items()
        ) + ".\n"  # fmt: skip
    threads = res.get("threads")
    cmd = "python benchmarks/native.py" + (" --threads 1" if threads == 1 else "")
    flags = " ".join(res.get("flags") or [])
    return (
        out
        + f"\n`{cmd}` ({threads} thread(s); kernel flags `{flags}`); {machine_line(res.get('machine'), res.get('load_average'))}.\n"
    )


def commands(res: dict) -> str:
    """``commands.py``: the commands a user runs, timed from outside."""
    rows = ["| command | wall time [s] | throws | throws/s | what it gives |", "|---|---|---|---|---|"]
    for r in res.get("commands", []):
        rate = "—" if not r.get("throws_per_s") else f"{r['throws_per_s']:,.0f}"
        rows.append(
            f"| `{r['command']}` | {r['wall_s']:.1f} | {r.get('throws') or '—'} | {rate} | {r.get('note', '')} |"
        )
    for d in res.get("differences", []):
        rows.append(
            f"| {d['label']} | {d['wall_s']:.1f} (difference) | {d['throws']:,} | **{d['throws_per_s']:,.0f}** | "
            f"{d.get('note', '')} |"
        )
    for k in res.get("kernel_in_process", []):
        rows.append(
            f"| {k['label']} ({k['backend']}, warm) | {k['wall_s']:.1f} | {k['throws']:,} | {k['throws_per_s']:,.0f} | "
            "the kernel's rate as the command calls it, a bound for the rate from outside: a difference above "
            "it is the scatter of the start-ups (about ±0.5 s between processes on 2 cores) |"
        )
    cache = res.get("compilation_cache", "")
    return (
        "\n".join(rows)
        + f"\n\n`python benchmarks/commands.py` (each command a fresh process, start-up, compile and files "
        f"included; JAX's compilation cache {cache}); {machine_line(res.get('machine'))}.\n"
    )


def fuzz(res: dict) -> str:
    """``fuzz.py``: the long fuzz's counts, per command and in all."""
    c = res["counts"]
    rows = [
        "| invocations | exit 0 | exit 2 | tracebacks | aborts | other exits | inputs changed | partial outputs "
        "| killed at the time limit |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| {c['invocations']} | {c['exit_0']} | {c['exit_2']} | {c['tracebacks']} | {c['aborts']} | "
        f"{c['other_exits']} | {c['inputs_changed']} | {c['partial_outputs']} | {c['timed_out']} "
        f"({c['timed_out'] - c['timed_out_not_explore']} of them `explore` serving) |",
    ]
    per = ", ".join(f"{k} {v}" for k, v in res.get("per_command", {}).items())
    return (
        "\n".join(rows) + f"\n\n`{res['command']}` ({per}; each a fresh process, at most {res['timeout_s']:.0f} s; "
        f"{res['wall_s'] / 60:.0f} min in all); {machine_line(res.get('machine'))}.\n"
    )


def gradients(res: dict) -> str:
    """``gradients.py``: the native kernel's gradient rate (14 tangents) beside its forward rate, and the
    agreement with XLA's derivatives."""
    rows = [
        "| precision, step | forward [traj/s] | gradients, 14 tangents [traj/s] | forward / gradient rate | native vs XLA (max relative) |"
    ]
    rows.append("|---|---|---|---|---|")
    for name in ("float32", "float64"):
        r = res.get(name)
        if not r:
            continue
        a = r.get("agreement")
        agree = (
            "—"
            if not a
            else f"{a['max_relative']:.1e} on {a['releases']:,} releases (<= {a['limit']:g}: {'met' if a['met'] else 'missed'})"
        )
        if a and "native_vs_float64" in a:  # float32: both kernels against XLA's float64 Jacobian
            agree += (
                f"; against XLA float64: native {a['native_vs_float64']:.1e}, XLA {a['xla_vs_float64']:.1e} "
                f"(d/d {a['native_vs_float64_worst']['variable']}, d/d {a['xla_vs_float64_worst']['variable']})"
            )
        cost = r["forward_traj_per_s"] / r["gradient_traj_per_s"]
        rows.append(
            f"| {name}, fixed step | {_rate(r['forward_traj_per_s'])} | {_rate(r['gradient_traj_per_s'])} | {cost:.1f} | {agree} |"
        )
        q = r.get("step_rule")
        if q:
            cost = q["forward_traj_per_s"] / q["gradient_traj_per_s"]
            rows.append(
                f"| {name}, step rule | {_rate(q['forward_traj_per_s'])} | {_rate(q['gradient_traj_per_s'])} | {cost:.1f} | |"
            )
    threads = res.get("threads")
    per_row = ", ".join(
        f"{name} {_rate(res[name]['per_row_traj_per_s'])}"
        for name in ("float32", "float64")
        if "per_row_traj_per_s" in res.get(name, {})
    )
    return (
        "\n".join(rows)
        + (
            f"\n\nRow by row (`jax.vmap(jax.jacfwd(...))` of one design at a time), fixed step: {per_row} traj/s."
            if per_row
            else ""
        )
        + f"\n\n`python benchmarks/gradients.py` ({threads or 'all'} thread(s), fixed step {res.get('step_s')} s with a "
        f"{res.get('t_max_s')} s bound, step rule with 20 s; load at the end {float((res.get('load_average_end') or [0])[0]):.1f}); {machine_line(res.get('machine'), res.get('load_average'))}.\n"
    )


#: Result kinds by the start of their file name.
KINDS = {"throughput": throughput, "native": native, "commands": commands, "fuzz": fuzz, "gradients": gradients}


def render(path: Path, res: dict | None = None) -> str | None:
    kind = next((k for k in KINDS if Path(path).name.startswith(k)), None)
    if kind is None:
        return None
    res = json.loads(Path(path).read_text()) if res is None else res
    return KINDS[kind](res)


def write(json_path: Path, res: dict | None = None) -> Path | None:
    """Write ``json_path``'s table beside it (``.md``); returns that path (None: no table for this kind)."""
    text = render(json_path, res)
    if text is None:
        return None
    md = Path(json_path).with_suffix(".md")
    md.write_text(text)
    return md


def main(argv=None) -> int:
    paths = [Path(p) for p in (sys.argv[1:] if argv is None else argv)] or sorted(RESULTS.glob("*.json"))
    for p in paths:
        md = write(p)
        if md is not None:
            print(f"wrote {md}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
