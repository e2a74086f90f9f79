"""The refinement benchmark's figures (:mod:`tuners.experiments.refine_bench`): costs, gaps closed, unsafe trials.

:func:`summarise` takes one record a cell (``method``, ``robot``, ``seed`` and the cell's ``cost_at``, ``unsafe``,
``sim_cost``, ``compute_s``) and computes, per robot and method, the median over seeds of the cost after each
checkpoint and the gap closed, (sim - cost) / (sim - reference); then, per method, the median over robots.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

__all__ = ["summarise"]


def _gap(sim: float, ref: float, cost: float) -> float:
    return (sim - cost) / (sim - ref) if np.isfinite(cost) and sim > ref else float("nan")


def summarise(records: list[dict], reference: str, checkpoints: tuple[int, ...]) -> dict:
    """{"robots": {robot: {"sim_cost", "reference_cost", method: {n: (cost, gap)}}}, "methods": {method: {...}}}."""
    ref = {r["robot"]: r["cost_at"][max(r["cost_at"], key=int)] for r in records if r["method"] == reference}
    sim = {r["robot"]: r["sim_cost"] for r in records}
    by = defaultdict(list)
    for r in records:
        if r["method"] != reference:
            by[(r["method"], r["robot"])].append(r)
    robots: dict = {k: {"sim_cost": sim[k], "reference_cost": ref.get(k, float("nan"))} for k in sorted(sim)}
    per_method: dict = defaultdict(lambda: {"gaps": defaultdict(list), "unsafe": 0, "runs": 0, "compute": []})
    for (method, robot), mine in sorted(by.items()):
        cell = {}
        for n in checkpoints:
            costs = [m["cost_at"][str(n)] for m in mine if str(n) in m["cost_at"]]
            if costs:
                cost = float(np.median(costs))
                cell[n] = (cost, _gap(sim[robot], ref.get(robot, float("nan")), cost))
                per_method[method]["gaps"][n].append(cell[n][1])
        robots[robot][method] = cell
        per_method[method]["unsafe"] += sum(m["unsafe"] for m in mine)
        per_method[method]["runs"] += len(mine)
        per_method[method]["compute"] += [m["compute_s"] for m in mine]
    methods = {
        m: {
            "median_gap": {
                n: float(np.nanmedian(g)) if np.isfinite(g).any() else float("nan") for n, g in v["gaps"].items()
            },  # fmt: skip
            "unsafe": v["unsafe"],
            "runs": v["runs"],
            "compute_s": float(np.mean(v["compute"])),
        }
        for m, v in per_method.items()
    }
    return {"robots": robots, "methods": methods, "checkpoints": tuple(checkpoints)}
