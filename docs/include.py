"""Put the tables the scripts write (``results/*.md``) into the pages that show them.

A page marks the place of a table with two comments; this script replaces what lies between
them by the file the first one names (a path from the repository root):

    <!-- include: benchmarks/results/throughput.md -->
    ... (written by this script) ...
    <!-- end include -->

    python docs/include.py           # update README.md, docs/*.md, benchmarks/ and experiments/ READMEs
    python docs/include.py --check   # exit 1 if a page does not hold its tables as they are

The figures in a table are the measuring script's (each table says its command and machine);
the prose around it says what they mean. ``tests/test_docs.py`` runs ``--check``.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = ("README.md", "docs/*.md", "benchmarks/README.md", "experiments/README.md", "experiments/results/*/README.md")
BLOCK = re.compile(r"(<!-- include: (?P<path>[^ ]+) -->\n)(?P<body>.*?)(<!-- end include -->)", re.S)


def pages() -> list[Path]:
    out: list[Path] = []
    for pattern in PAGES:
        out += sorted(ROOT.glob(pattern))
    return out


def render(text: str, page: Path) -> str:
    def sub(m: re.Match) -> str:
        src = ROOT / m.group("path")
        if not src.is_file():
            raise SystemExit(f"{page.relative_to(ROOT)}: includes {m.group('path')}, which does not exist")
        body = src.read_text()
        return m.group(1) + body + ("" if body.endswith("\n") else "\n") + m.group(4)

    return BLOCK.sub(sub, text)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="exit 1 if a page is out of date")
    a = p.parse_args(argv)
    stale = []
    for page in pages():
        old = page.read_text()
        new = render(old, page)
        if new != old:
            stale.append(page.relative_to(ROOT))
            if not a.check:
                page.write_text(new)
    if a.check and stale:
        print(f"out of date: {', '.join(map(str, stale))}: run python docs/include.py", file=sys.stderr)
        return 1
    if not a.check:
        print(f"updated {len(stale)} page(s)" + (f": {', '.join(map(str, stale))}" if stale else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
