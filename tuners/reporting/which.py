"""The "which controller for my robot" table (:mod:`tuners.experiments.which`) as Markdown and CSV."""

from __future__ import annotations

__all__ = ["COLUMNS", "to_csv", "to_markdown"]

#: (key, header, format) of each column.
COLUMNS = (
    ("controller", "controller", "{}"),
    ("gains", "gains", "{}"),
    ("task", "task", "{}"),
    ("cost", "cost", "{:.3g}"),
    ("rms_cm", "RMS error (cm)", "{:.3g}"),
    ("peak_torque", "peak torque (N m)", "{:.3g}"),
    ("robust_diverged", "robust: diverged", "{}"),
    ("robust_k", "of scenarios", "{}"),
    ("robust_worst_rms_cm", "robust: worst RMS (cm)", "{:.3g}"),
    ("timed", "compute of", "{}"),
    ("step_us_p50", "step p50 (µs)", "{:.0f}"),
    ("step_us_p95", "step p95 (µs)", "{:.0f}"),
    ("step_us_p99", "step p99 (µs)", "{:.0f}"),
)


def to_markdown(rows: list[dict], *, budget: int, seeds: list[int], threads: list[dict] = ()) -> str:
    mppi_default = any(r["controller"] == "mppi" and r.get("gains", "default") == "default" for r in rows)
    mine = [r for r in rows if r["controller"] == "nmpc"]
    nmpc_k = "/".join(str(k) for k in sorted({r["robust_k"] for r in mine}))
    models = "/".join(sorted({MODEL_NAMES.get(r.get("predicts"), "eq. 22") for r in mine}))
    nmpc = (f" The NMPC runs at its default weights, predicting with {models}, its torques bounded at the motors',"
            f" on the first {nmpc_k} of the robust scenarios." if mine else "")  # fmt: skip
    head = [
        "# Which controller for my robot",
        "",
        "The example robot (12 kg, 0.4 kg m^2, 8 cm wheels, 0.4 m track) on the physical plant, motors "
        f"saturating at 5 N m. Tuned by CMA-ES, {budget} episodes, seeds {', '.join(map(str, seeds))}; the "
        "median seed's gains scored."
        + (" MPPI's default row runs at Nav2's settings and its default weights." if mppi_default else "")
        + nmpc
        + " Robust: the robust preset's scenarios (mass, inertia, friction, sensor noise, disturbance, start "
        "offsets) at the same motors. Compute: one robot's controller per 20 ms control step, as the column "
        "says (`python -m tuners.which`).",
        "",
        "| " + " | ".join(h for _, h, _ in COLUMNS) + " |",
        "|" + "|".join("---" if k in TEXT else "---:" for k, _, _ in COLUMNS) + "|",
    ]
    body = ["| " + " | ".join(f.format(r.get(k, "")) for k, _, f in COLUMNS) + " |" for r in rows]
    if threads:
        body += ["", "## MPPI per control step, compiled (µs; the control period is 20,000)", ""]
        body += ["| task | threads | p50 | p95 | p99 | max | steps |", "|---|---:|---:|---:|---:|---:|---:|"]
        body += [f"| {r['task']} | {r['threads']} | {r['p50']:.0f} | {r['p95']:.0f} | {r['p99']:.0f} | "
                 f"{r['max']:.0f} | {r['steps']} |" for r in threads]  # fmt: skip
    return "\n".join(head + body) + "\n"


TEXT = ("controller", "gains", "task", "timed")
#: The NMPC's prediction models (``wmr_gym.controllers.nmpc.MODELS``) in words.
MODEL_NAMES = {"paper": "eq. 22", "no_slip": "the physical plant's no-slip model"}


def to_csv(rows: list[dict]) -> str:
    keys = [k for k, _, _ in COLUMNS]
    return ",".join(keys) + "\n" + "".join(",".join(repr(r[k]) if isinstance(r[k], float) else str(r[k])
                                                    for k in keys) + "\n" for r in rows)  # fmt: skip
