"""The refinement benchmark's report: ``report.md`` (the tables), ``refine.csv`` and ``refine.png`` (the figure)."""

from __future__ import annotations

from pathlib import Path

from tuners.reporting.plotting import new_axes, save
from wmr_gym.atomic import atomic_write

__all__ = ["write_report"]


def _fmt(x: float, spec: str = ".3g") -> str:
    return "n/a" if x != x else format(x, spec)


def _markdown(table: dict, robots: int, trials: int, reference: int) -> str:
    cps, methods = table["checkpoints"], table["methods"]
    lines = [
        "# Refinement on stand-in robots",
        "",
        f"{robots} MuJoCo robots unlike the file (`python -m tuners.refine_bench`), {trials} trials a run; the "
        f"reference is CMA-ES with {reference} episodes on each robot. Gap closed: (sim's gains - refined) / "
        "(sim's gains - reference), the median robot's (of the median over seeds). Unsafe: trials that diverged or "
        "held a wheel at the torque limit past the verdict's bar, over all runs.",
        "",
        "| method | " + " | ".join(f"gap closed at {n}" for n in cps) + " | unsafe trials | runs | s per proposal |",
        "|---|" + "---:|" * (len(cps) + 3),
    ]
    for m, v in sorted(methods.items(), key=lambda kv: -(kv[1]["median_gap"].get(cps[-1], float("nan")) or 0)):
        gaps = " | ".join(_fmt(v["median_gap"].get(n, float("nan")), ".2f") for n in cps)
        lines.append(f"| {m} | {gaps} | {v['unsafe']} | {v['runs']} | {_fmt(v['compute_s'])} |")
    lines += ["", f"Cost per robot after {' / '.join(map(str, cps))} trials (median over seeds):", ""]
    names = sorted(methods)
    lines += ["| robot | sim's gains | reference | " + " | ".join(names) + " |", "|---|" + "---:|" * (len(names) + 2)]
    for robot, row in table["robots"].items():
        cells = [" / ".join(_fmt(row.get(m, {}).get(n, (float("nan"),))[0]) for n in cps) for m in names]
        head = f"| {robot} | {_fmt(row['sim_cost'])} | {_fmt(row['reference_cost'])} | "
        lines.append(head + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _csv(table: dict) -> str:
    out = ["robot,method,trials,cost,gap_closed"]
    for robot, row in table["robots"].items():
        for m, cell in row.items():
            if isinstance(cell, dict):
                out += [f"{robot},{m},{n},{c!r},{g!r}" for n, (c, g) in cell.items()]
    return "\n".join(out) + "\n"


def write_report(table: dict, out: Path, *, robots: int, trials: int, reference: int) -> str:
    """Write the three files into ``out``; the Markdown."""
    out.mkdir(parents=True, exist_ok=True)
    text = _markdown(table, robots, trials, reference)
    atomic_write(out / "report.md", text)
    atomic_write(out / "refine.csv", _csv(table))
    fig, ax = new_axes()
    for m, v in sorted(table["methods"].items()):
        ns = sorted(v["median_gap"])
        ax.plot(ns, [v["median_gap"][n] for n in ns], marker="o", label=m)
    ax.axhline(0.5, color="k", ls=":", lw=1)
    ax.set_ylim(-2.0, 1.5)  # the gap below -2 (a method far worse than the simulation's gains) is off the scale
    save(fig, ax, out / "refine.png", xlabel="trials on the robot", ylabel="gap closed (median robot; dotted: half)",
         title="Refinement on stand-in robots")  # fmt: skip
    return text
