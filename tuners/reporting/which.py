"""The "which controller for my robot" table (:mod:`tuners.experiments.which`) as Markdown and CSV."""

from __future__ import annotations

__all__ = ["COLUMNS", "to_csv", "to_markdown"]

#: (key, header, format) of each column.
COLUMNS = (
    ("controller", "controller", "{}"),
    ("gains", "gains", "{}"),
    ("task", "task", "{}"),
    ("cost", "cost", "{:.3g}"),
    ("seed_spread", "tuned cost max/min over seeds", "{}"),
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
    robust = "/".join(str(k) for k in sorted({r["robust_k"] for r in rows if r["controller"] != "nmpc"})) or "none"
    head = [
        "# Which controller for my robot",
        "",
        "The example robot (12 kg, 0.4 kg m^2, 8 cm wheels, 0.4 m track) on the physical plant, motors "
        f"saturating at 5 N m. Tuned by CMA-ES, {budget} episodes, seeds {', '.join(map(str, seeds))}; the "
        "median seed's gains scored."
        + (
            " MPPI's default row is the MPPI sampler, own cost: Nav2's sampler settings (batch_size, time_steps, "
            "temperature, gamma, vx_std, wz_std, the limits) but model_dt 0.04 s, and our tracking cost, not "
            "Nav2's critics, at its default weights."
            if mppi_default
            else ""
        )
        + nmpc
        + f" Robust: {robust} of the robust preset's scenarios (mass, inertia, friction, sensor noise, "
        "disturbance, start offsets) at the same motors. Compute: one robot's controller per 20 ms control "
        "step, as the column says (`python -m tuners.which`).",
        "",
        "The cost is the mean squared error of e_x and e_y (m^2) plus that of e_theta (rad^2), weighted 1:1:1: "
        "a heading error of 1 degree (3.0e-4 rad^2) weighs as much as a position error of 1.75 cm. The seed "
        "column is the largest tuned cost of the seeds over the smallest: how far one tuning run can land from "
        "another.",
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
