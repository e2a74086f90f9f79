"""Every Python block of the README runs as written.

The blocks run in order in one fresh interpreter (as a reader pastes them into one
session), in a scratch folder where a small ``python -m tuners.compare`` has left
the files the pandas block reads.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)


#: The documents whose Python blocks run as written: the README and the user guide.
DOCUMENTS = ("README.md", "docs/guide.md")


@pytest.mark.parametrize("document", DOCUMENTS)
def test_the_documents_have_python_blocks(document):
    blocks = python_blocks((ROOT / document).read_text())
    assert len(blocks) >= 3 and all(b.strip() for b in blocks)


@pytest.mark.slow
@pytest.mark.parametrize("document", DOCUMENTS)
def test_every_python_block_of_the_documents_runs(tmp_path, document):
    blocks = python_blocks((ROOT / document).read_text())
    flags = "--tuners igwo,random --seeds 0-1 --budget 40 --population 10 --out runs/compare --export csv"
    compare = [sys.executable, "-m", "tuners.compare", *flags.split(), "--no-progress", "--jobs", "1"]
    env = {"MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    subprocess.run(compare, cwd=tmp_path, check=True, capture_output=True, timeout=300, env=env)
    script = tmp_path / "readme_blocks.py"
    script.write_text("\n\n".join(f"# --- block {i + 1}\n{b}" for i, b in enumerate(blocks)))
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                          env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
