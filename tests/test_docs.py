"""The documentation is what its generators give: the API reference from the docstrings
(docs/gen_api.py) and the tables of figures from the files the measuring scripts wrote
(docs/include.py)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("script", ["docs/gen_api.py", "docs/include.py"])
def test_generated_docs_are_current(script):
    r = subprocess.run([sys.executable, str(ROOT / script), "--check"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr


def test_api_reference_covers_every_exported_name():
    import discus_jax as dj

    text = (ROOT / "docs" / "api.md").read_text()
    missing = [n for n in dj.__all__ if f"### `{n}" not in text]
    assert not missing, missing
