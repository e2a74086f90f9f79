"""Per-step compute (:func:`wmr_gym.bench.per_step_compute`) as a Markdown table: one row per controller."""

from __future__ import annotations

__all__ = ["compute_lines"]


def compute_lines(rows: list[dict], task: str) -> list[str]:
    """A section: p50, p95 and p99 (µs) of each controller's compute per control step, and what was timed."""
    out = [f"## Compute per control step ({task}, default parameters; the period is 20,000 µs)", "",
           "| controller | compute of | p50 (µs) | p95 (µs) | p99 (µs) |", "|---|---|---:|---:|---:|"]  # fmt: skip
    out += [f"| {r['controller']} | {r['timed']} | {r['step_us_p50']:.0f} | {r['step_us_p95']:.0f} | "
            f"{r['step_us_p99']:.0f} |" for r in rows]  # fmt: skip
    return out + [""]
