"""The notebooks run top to bottom (small budgets) in a scratch folder, and show what they promise.

Beyond nbclient's own check (no cell raised), each notebook must show its
figures (image outputs) and print numbers in the range its text says.
"""

import os
import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
NUMBER = r"([-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?)"

#: notebook -> (figures at least, [(pattern with one number, low, high), ...], texts that must appear)
EXPECTED = {
    "01_quickstart": (
        2,
        [
            (rf"cost {NUMBER}", 1e-7, 1.0),  # one env step with mid-box gains
            (rf"MSE \[e_x, e_y, e_theta\]: \[\s*{NUMBER}", 1e-7, 1e-4),  # e_x of the paper's gains: ~9.5e-6 m^2
            (rf"best {NUMBER}", 1e-7, 1.0),
        ],
        [],
    ),
    "02_paper_reproduction": (5, [], ["All baselines on all tasks", "Which of the paper"]),
    "03_rl_vs_metaheuristics": (1, [(rf"cost {NUMBER}", 1e-7, 1.0)], ["igwo", "ppo"]),
    "05_torque_limits": (
        2,
        [
            (rf"peak torque {NUMBER} N m at t = 0.00 s", 60, 80),  # the paper's gains: 70.8 N m at start-up
            (rf"feasibility: tracking cost {NUMBER}", 1e-7, 1.0),
            (rf"saturating: tracking cost {NUMBER}", 1e-8, 1e-3),
        ],
        ["feasible True", "## s_shape, saturating", "Winner:"],
    ),
    "06_rl_vs_metaheuristics_study": (
        2,
        [(rf"exit {NUMBER}", 0, 0)],
        ["## Headline", "lowest IQM per problem and budget:", "## Compute per evaluation", "sac", "landscape"],
    ),
    "07_hardware_in_the_loop": (
        1,
        [(rf"checkpoint after 8 batches, {NUMBER} episodes", 80, 80), (rf"best cost {NUMBER}", 1e-6, 1e-2)],
        ["same as an uninterrupted run: True"],
    ),
    "04_beyond_the_paper": (
        1,
        [
            (rf"tuned on nominal: nominal cost {NUMBER}", 1e-7, 1.0),
            (rf"tuned on robust: nominal cost {NUMBER}", 1e-7, 1.0),
        ],
        ["same rows on both backends: True"],
    ),
}


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 3
    assert {p.stem for p in NOTEBOOKS} == set(EXPECTED), "every notebook has its expected outputs listed here"


def _outputs(nb) -> tuple[str, int]:
    """All text the notebook showed, and how many images."""
    text, images = [], 0
    for cell in nb.cells:
        for out in cell.get("outputs", []) if cell.cell_type == "code" else []:
            if out.output_type == "stream":
                text.append(out.text)
            data = out.get("data", {})
            images += "image/png" in data
            text += [data[k] for k in ("text/plain", "text/markdown") if k in data]
    return "\n".join(text), images


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
@pytest.mark.slow
def test_notebook_executes_and_shows_its_results(path, tmp_path, monkeypatch):
    nb = nbformat.read(path, as_version=4)
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")  # figures inline, whatever CI sets
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    text, images = _outputs(nb)
    figures, numbers, texts = EXPECTED[path.stem]
    assert images >= figures, f"{images} figures shown, {figures} expected"
    for pattern, low, high in numbers:
        found = re.search(pattern, text)
        assert found, f"nothing matches {pattern!r}"
        assert low <= float(found.group(1)) <= high, f"{found.group(0)} outside [{low}, {high}]"
    for expected in texts:
        assert expected in text
