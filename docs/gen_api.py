"""Write docs/api.md, the reference of every name ``discus_jax`` exports, from the docstrings.

    python docs/gen_api.py           # rewrite docs/api.md
    python docs/gen_api.py --check   # exit 1 if docs/api.md is not what the docstrings give

Each name gets its kind, its home module, its signature (functions and classes) and the
docstring's first paragraph; names are grouped by the part of the package they belong to,
in the order data flows from a release to a front. ``tests/test_docs.py`` runs ``--check``.
"""

from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent / "api.md"

#: Home module -> section title, in the order of the package's data flow.
SECTIONS = {
    "discus_jax.variables": "Table 1: the 14 variables and the conditions",
    "discus_jax.implements": "Implements: the World Athletics discus classes",
    "discus_jax.aero": "Aerodynamics (eq 16)",
    "discus_jax.solvers": "Solvers",
    "discus_jax.step_rule": "The per-throw step",
    "discus_jax.flight": "A throw's outputs (eqs 17, 19-20)",
    "discus_jax.throw": "One throw",
    "discus_jax.reference": "The accurate reference",
    "discus_jax.batch": "Many throws: batch simulator and backends",
    "discus_jax.sharding": "Devices and hosts",
    "discus_jax.native": "The native CPU kernel",
    "discus_jax.robustness": "Evaluation under errors (eq 18)",
    "discus_jax.objectives": "Objectives and the sweet spot",
    "discus_jax.search": "Searches",
    "discus_jax.optimization": "Optimization runs",
    "discus_jax.refinement": "Gradient refinement",
    "discus_jax.sensitivities": "Sensitivities",
    "discus_jax.calibration": "Calibration to observed throws",
}


def _home(obj, name: str) -> str:
    mod = getattr(obj, "__module__", None) or ""
    for prefix in sorted(SECTIONS, key=len, reverse=True):
        if mod == prefix or mod.startswith(prefix + "."):
            return prefix
    return mod


def _summary(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    para = doc.split("\n\n")[0].strip()
    return " ".join(line.strip() for line in para.splitlines())


def _signature(obj) -> str:
    try:
        sig = str(inspect.signature(obj))
    except (TypeError, ValueError):
        return ""
    return sig if len(sig) <= 160 else sig[:157] + "...)"


def _constant_doc(module: str, name: str) -> str:
    """The ``#:`` comment lines above ``name``'s assignment in ``module``'s source (Sphinx's convention)."""
    import importlib
    import re

    importlib.import_module(module)
    sources = []
    for m in sorted(k for k in sys.modules if k == module or k.startswith(module + ".")):
        try:
            sources += inspect.getsource(sys.modules[m]).splitlines()
        except (OSError, TypeError):
            continue
    lines = sources
    for i, line in enumerate(lines):
        if re.match(rf"^{name}\s*(:[^=]*)?=", line):
            doc = []
            j = i - 1
            while j >= 0 and lines[j].startswith("#:"):
                doc.insert(0, lines[j][2:].strip())
                j -= 1
            return " ".join(doc)
    return ""


def _kind(obj) -> str:
    if inspect.isclass(obj):
        return "class"
    if callable(obj):
        return "function"
    return "constant"


def render() -> str:
    import discus_jax as dj

    rows: dict[str, list[str]] = {}
    for name in dj.__all__:
        obj = getattr(dj, name)
        kind = _kind(obj)
        home = _home(obj, name) if kind != "constant" else None
        if home is None:  # a constant: the module that defines it
            home = next((m for m in SECTIONS if name in getattr(sys.modules.get(m), "__all__", ())), "discus_jax")
        head = f"### `{name}{_signature(obj) if kind != 'constant' else ''}`"
        if kind == "constant":
            value = f" = `{obj!r}`" if isinstance(obj, (int, float, str)) else ""
            shape = f" `float{list(obj.shape)}`" if hasattr(obj, "shape") else ""
            text = (_constant_doc(home, name) + shape + value).strip()
        else:
            text = _summary(obj)
        rows.setdefault(home, []).append(f"{head}\n\n*{kind}*, `{home}`. {text}\n")
    out = [
        "# API reference",
        "",
        "Every name `import discus_jax as dj` exports, grouped by the part of the package it belongs to.",
        "Written by `python docs/gen_api.py` from the docstrings (the modules' own docstrings give the",
        "maths); do not edit by hand.",
        "",
    ]
    for home in [*SECTIONS, *sorted(set(rows) - set(SECTIONS))]:
        if home in rows:
            out += [f"## {SECTIONS.get(home, home)}", "", *rows[home]]
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="exit 1 if docs/api.md is out of date")
    a = p.parse_args(argv)
    text = render()
    if a.check:
        if not OUT.exists() or OUT.read_text() != text:
            print(f"{OUT} is out of date: run python docs/gen_api.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
