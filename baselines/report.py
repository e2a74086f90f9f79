"""The reproduction report: tables beside the paper's numbers, figures, and verdicts."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from baselines.metrics import trace_metrics, write_csv
from baselines.paper import PAPER, SETTLE_TOL, TASKS
from baselines.registry import NMPC_ROWS, NMPC_TUNER, make_baseline
from wmr_gym import controller_spec, make_objective
from wmr_gym.atomic import atomic_write

OURS = "lqr_fopid"
KINEMATIC_CAUSE = (
    "with the paper's order ranges the FOPID is nearly a proportional law on e1 and on e3 + atan(e2 / L), "
    "while backstepping feeds the cross-track error through v_r k2 e2 with its own tuned gain; both run on the "
    "same LQR dynamic loop here, so the kinematic law decides, and the paper's [11] ran its own model and gains"
)
DYNAMIC_CAUSE = (
    "our BSC-FOPID inverts the model on its dynamic loop, so its velocity FOPIDs (gains up to 20 1/s) make the "
    "body speeds follow the backstepping commands almost at once, while the LQR loop of ours follows them "
    "through the 0.1 s feed-forward filter and an LQR whose closed-loop time constants are seconds (I = 2.5, "
    "R in [0.1, 20]); it pays with several times the torque. [5]'s own dynamic loop is not available"
)
TORQUE_CAUSE = (
    "eqs. (16)-(19) give each wheel the inertia I = 2.5 kg m^2 of Table 1, so spinning a wheel up to "
    "V/r = 3 rad/s within the 0.1 s feed-forward filter needs ~2.5 x 3 / 0.1 = 75 N m, and each arc entry "
    "(wheel speeds change by +-omega D / (2 r) = +-1.62 rad/s) ~40 N m; torques under 0.2 N m would need "
    "a wheel inertia hundreds of times smaller. We do not change the model to hide it."
)


def _parameters(name: str, task: str, seeds, tuned):
    """(controller, parameters (k, d), seeds) of a row of the report: a baseline, or one of the NMPC's rows."""
    if name in NMPC_ROWS:  # the NMPC at its default weights, or tuned with seed 0 (reproduce.py)
        spec = controller_spec("nmpc")
        if name == "nmpc_default":
            return "nmpc", np.array([spec.default]), [None]
        return "nmpc", np.array([tuned[("nmpc", task, 0)].best_gains]), [0]
    b = make_baseline(name)
    if b.tunable:
        return name, np.array([tuned[(name, task, s)].best_gains for s in seeds]), list(seeds)
    return name, np.array([b.default]), [None]


def _label(name: str) -> str:
    """A row's label: the baseline's, or the NMPC's with which weights it runs."""
    if name in NMPC_ROWS:
        return "NMPC, default weights" if name == "nmpc_default" else f"NMPC, weights tuned by {NMPC_TUNER}"
    return make_baseline(name).label


def _evaluate(names, seeds, tuned, problem):
    """Simulate every baseline's parameters per task and seed, with traces."""
    runs = {}
    for task in TASKS:
        for name in names:
            controller, params, used = _parameters(name, task, seeds, tuned)
            obj = make_objective(task, controller=controller, **problem)
            res = obj.evaluate(params, record=True)
            per_seed = []
            for i, seed in enumerate(used):
                one = res.take(i)
                per_seed.append(
                    {"seed": seed, "params": params[i], "result": one, **trace_metrics(one, obj.problem.task)}
                )
            runs[(name, task)] = per_seed
    return runs


def _median_run(runs):
    costs = [r["result"].cost[0] for r in runs]
    return runs[int(np.argsort(costs)[len(costs) // 2])]


def _stat(values):
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def _fmt(x, digits=3):
    if isinstance(x, float) and math.isinf(x):
        return "not settled"
    return f"{x:.{digits}e}"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell (its pipes escaped)."""
    return str(text).replace("|", "\\|")


def _pm(values):
    m, s = _stat(values)
    return f"{m:.3e} ± {s:.1e}" if len(values) > 1 else f"{m:.3e}"


def write_report(out: Path, names, seeds, tuned, problem, *, budget: int, tuner: str, quick: bool) -> None:
    runs = _evaluate(names, seeds, tuned, problem)
    md = ["# Reproduction of Hussein, FME Transactions 51 (2023) 140-148\n"]
    if quick:
        md.append("**Quick mode: tiny budgets, coarse control period. These numbers check the pipeline only.**\n")
    dt = problem.get("sim", {}).get("dt", 0.02)
    md.append(
        f"Every tunable controller tuned by `{tuner}` with {budget} evaluations per task and seed "
        f"(seeds {', '.join(map(str, seeds))}), control period {dt} s. Mean ± sd over seeds where tuning "
        "is involved. MSE in m^2, m^2, rad^2 (the paper labels them m and rad).\n"
    )
    if "nmpc" in names:
        nmpc_budget = next((r.budget for (n, _, _), r in tuned.items() if n == "nmpc"), None)
        md.append(
            f"`nmpc_default` is the nonlinear MPC at its default weights; `nmpc` has its six weights tuned by "
            f"`{NMPC_TUNER}` with {nmpc_budget} episodes per task (population 6, seed 0). Its peak torque is 0 on "
            "eq. 22: the wheel torques drive only the wheel speeds, which no cost asks for, so the MPC moves the "
            "robot with the body forces alone.\n"
        )
    _all_tasks(out, md, names, runs)
    verdicts = []
    if OURS in names:
        _s_shape(out, md, names, runs, verdicts)
    if OURS in names and "integral_backstepping" in names:
        _circle(out, md, runs, verdicts)
    if OURS in names and "bsc_fopid" in names:
        _figure8(out, md, runs, verdicts)
    if OURS in names and ("pid_lqr" in names or "pid_lqr_integer" in names):
        _ablation(md, names, runs)
    md.append("## Which of the paper's claims hold here\n")
    md.extend(f"- {v}" for v in verdicts)
    md.append("")
    atomic_write(out / "report.md", "\n".join(md) + "\n")


def _all_tasks(out, md, names, runs):
    header = ["baseline", "task", "runs", "cost_mean", "cost_sd", "mse_x", "mse_y", "mse_theta", "peak_torque"]
    rows = []
    md.append("## All baselines on all tasks\n")
    md.append("| controller | task | runs | cost | MSE e_x | MSE e_y | MSE e_theta | peak torque (N m) |")
    md.append("|---|---|---:|---:|---:|---:|---:|---:|")
    for task in TASKS:
        for name in names:
            rs = runs[(name, task)]
            costs = [r["result"].cost[0] for r in rs]
            mse = np.array([r["result"].mse[0] for r in rs])
            m, s = _stat(costs)
            torque = float(np.mean([r["peak_torque"] for r in rs]))
            rows.append([name, task, len(rs), m, s, *mse.mean(axis=0), torque])
            md.append(
                f"| {_label(name)} | {task} | {len(rs)} | {_pm(costs)} | {mse[:, 0].mean():.3e} | "
                f"{mse[:, 1].mean():.3e} | {mse[:, 2].mean():.3e} | {torque:.1f} |"
            )
    md.append("")
    write_csv(out / "all_tasks.csv", header, rows)


def _s_shape(out, md, names, runs, verdicts):
    ours = runs[(OURS, "s_shape")]
    paper_run = runs.get(("paper_gains", "s_shape"))
    cols = [("LQR-FOPID-IGWO, ours (tuned)", ours)]
    if paper_run:
        cols.append(("paper's gains, ours", paper_run))
    quantities = [
        ("MSE e_x (m^2)", lambda r: r["result"].mse[0, 0], PAPER["s_shape_mse"][0]),
        ("MSE e_y (m^2)", lambda r: r["result"].mse[0, 1], PAPER["s_shape_mse"][1]),
        ("MSE e_theta (rad^2)", lambda r: r["result"].mse[0, 2], PAPER["s_shape_mse"][2]),
        ("max |e_x| at the start (m)", lambda r: r["startup_max_ex"], PAPER["s_shape_max_err"][0]),
        ("max |e_y| at the start (m)", lambda r: r["startup_max_ey"], PAPER["s_shape_max_err"][1]),
        ("max |e_theta| at the start (rad)", lambda r: r["startup_max_etheta"], PAPER["s_shape_max_err"][2]),
        ("max |e_theta| over the run (rad)", lambda r: r["max_abs_etheta"], PAPER["s_shape_max_err"][2]),
        (
            f"start-up settle time, |e| < {SETTLE_TOL * 1e3:.0f} mm (s)",
            lambda r: r["settle_time"],
            PAPER["s_shape_settle"],
        ),
        ("peak wheel torque (N m)", lambda r: r["peak_torque"], PAPER["s_shape_peak_torque"]),
        ("median |wheel torque| (N m)", lambda r: r["median_torque"], PAPER["s_shape_peak_torque"]),
    ]
    md.append("## S-shape: against the paper (section 5, Fig. 4-7)\n")
    md.append("| quantity | " + " | ".join(c for c, _ in cols) + " | paper |")
    md.append("|---|" + "---:|" * (len(cols) + 1))
    csv_rows = []
    for q, fn, paper in quantities:
        vals = [float(np.mean([fn(r) for r in rs])) for _, rs in cols]
        md.append(f"| {_cell(q)} | " + " | ".join(_fmt(v) for v in vals) + f" | {paper:.3e} |")
        csv_rows.append([q, *vals, paper])
    md.append("")
    write_csv(out / "s_shape_vs_paper.csv", ["quantity", *[c for c, _ in cols], "paper"], csv_rows)
    rep = _median_run(ours)
    figs = _s_shape_figures(out, rep, paper_run[0] if paper_run else None)
    md.extend(f"![{f.stem}]({f.name})" for f in figs)
    md.append("")
    mse = np.mean([r["result"].mse[0] for r in ours], axis=0)
    ratio = mse / np.array(PAPER["s_shape_mse"])
    verdicts.append(
        "S-shape MSE [e_x, e_y, e_theta]: ours "
        f"[{mse[0]:.2e}, {mse[1]:.2e}, {mse[2]:.2e}] against the paper's [6.589e-4, 8.421e-5, 4.01e-3] "
        f"({', '.join(f'{x:.2g}x' for x in ratio)} of the paper's). The paper's tracking quality is "
        + ("reached or bettered in every component." if np.all(ratio <= 1) else "not reached in every component.")
    )
    settle = float(np.median([r["settle_time"] for r in ours]))
    verdicts.append(
        f"'All errors go to zero after about 3 s': the start-up error of ours falls below {SETTLE_TOL * 1e3:.0f} mm "
        f"after {settle:.2f} s (median over seeds); "
        + ("consistent with the paper." if settle <= 4.0 else "slower than the paper says.")
        + " The errors do not stay at zero: every arc entry steps omega_d and excites them again "
        f"(max |e_theta| over the run {np.mean([r['max_abs_etheta'] for r in ours]):.3f} rad)."
    )
    peak = float(np.mean([r["peak_torque"] for r in ours]))
    verdicts.append(
        f"'Torques do not exceed 0.2 N m': does not hold: peak {peak:.1f} N m, median "
        f"{np.mean([r['median_torque'] for r in ours]):.2f} N m. Likeliest cause: {TORQUE_CAUSE}"
        if peak > PAPER["s_shape_peak_torque"]
        else "'Torques do not exceed 0.2 N m': holds."
    )


def _circle(out, md, runs, verdicts):
    ours, ib = runs[(OURS, "circle")], runs[("integral_backstepping", "circle")]
    md.append("## Circle: ours against integral backstepping after [11] (Fig. 8-9)\n")
    md.append("| quantity | LQR-FOPID-IGWO (ours) | integral backstepping after [11] | paper |")
    md.append("|---|---:|---:|---|")
    rows = []
    for q, fn, paper in [
        ("cost", lambda r: r["result"].cost[0], ""),
        ("MSE e_x (m^2)", lambda r: r["result"].mse[0, 0], ""),
        ("MSE e_y (m^2)", lambda r: r["result"].mse[0, 1], ""),
        ("MSE e_theta (rad^2)", lambda r: r["result"].mse[0, 2], ""),
        (f"settle time, |e| < {SETTLE_TOL * 1e3:.0f} mm (s)", lambda r: r["settle_time"], "ours ~1 s"),
        ("max |e_x| (m)", lambda r: r["max_abs_ex"], ""),
        ("max |e_y| (m)", lambda r: r["max_abs_ey"], "[11]: within [-0.01, 0] m"),
    ]:
        a, b = float(np.mean([fn(r) for r in ours])), float(np.mean([fn(r) for r in ib]))
        md.append(f"| {_cell(q)} | {_fmt(a)} | {_fmt(b)} | {_cell(paper)} |")
        rows.append([q, a, b, paper])
    md.append("")
    write_csv(out / "circle_vs_11.csv", ["quantity", "lqr_fopid", "integral_backstepping", "paper"], rows)
    ro, rb = _median_run(ours), _median_run(ib)
    figs = _circle_figures(out, ro, rb)
    md.extend(f"![{f.stem}]({f.name})" for f in figs)
    md.append("")
    co, cb = np.mean([r["result"].cost[0] for r in ours]), np.mean([r["result"].cost[0] for r in ib])
    verdicts.append(
        "Circle, ours better than integral backstepping after [11]: "
        + ("holds" if co < cb else "does not hold")
        + f" (mean cost {co:.3e} against {cb:.3e}, both tuned with the same harness and budget)."
        + ("" if co < cb else f" Likeliest cause: {KINEMATIC_CAUSE}.")
    )
    lo = min(r["ex_range_after_2s"][0] for r in ib), min(r["ey_range_after_2s"][0] for r in ib)
    hi = max(r["ex_range_after_2s"][1] for r in ib), max(r["ey_range_after_2s"][1] for r in ib)
    verdicts.append(
        f"'[11]'s errors oscillate between -0.01 and 0 m': here its e_x stays in [{lo[0]:.4f}, {hi[0]:.4f}] m and "
        f"e_y in [{lo[1]:.4f}, {hi[1]:.4f}] m after 2 s. Our [11] is the standard integral backstepping, tuned, on "
        "the same LQR dynamic loop; the paper's [11] ran its own gains and model, which are not available here."
    )
    so = float(np.median([r["settle_time"] for r in ours]))
    when = "never" if math.isinf(so) else f"after {so:.2f} s"
    verdicts.append(
        f"'Ours settles in about 1 s on the circle': its error falls below {SETTLE_TOL * 1e3:.0f} mm {when}."
    )


def _figure8(out, md, runs, verdicts):
    ours, bsc = runs[(OURS, "figure8")], runs[("bsc_fopid", "figure8")]
    mo = np.mean([r["result"].mse[0] for r in ours], axis=0)
    mb = np.mean([r["result"].mse[0] for r in bsc], axis=0)
    md.append("## 8-shape: Table 3 re-run (BSC-FOPID after [5] against ours)\n")
    md.append("| controller | MSE e_x | MSE e_y | MSE e_theta |")
    md.append("|---|---:|---:|---:|")
    md.append(f"| BSC-FOPID after [5], ours | {mb[0]:.3e} | {mb[1]:.3e} | {mb[2]:.3e} |")
    md.append(f"| LQR-FOPID-IGWO, ours | {mo[0]:.3e} | {mo[1]:.3e} | {mo[2]:.3e} |")
    p5, po = PAPER["figure8_bsc_fopid"], PAPER["figure8_ours"]
    md.append(f"| BSC-FOPID [5], paper | {p5[0]:.3e} | {p5[1]:.3e} | {p5[2]:.3e} |")
    md.append(f"| LQR-FOPID-IGWO, paper | {po[0]:.3e} | {po[1]:.3e} | {po[2]:.3e} |")
    md.append("")
    write_csv(
        out / "figure8_table3.csv",
        ["controller", "mse_x", "mse_y", "mse_theta"],
        [
            ["bsc_fopid (ours)", *mb],
            ["lqr_fopid (ours)", *mo],
            ["bsc_fopid [5] (paper)", *p5],
            ["lqr_fopid (paper)", *po],
        ],
    )
    figs = _figure8_figures(out, _median_run(ours), _median_run(bsc))
    md.extend(f"![{f.stem}]({f.name})" for f in figs)
    md.append("")
    better = mo < mb
    to, tb = np.mean([r["peak_torque"] for r in ours]), np.mean([r["peak_torque"] for r in bsc])
    verdicts.append(
        "8-shape (Table 3), ours better than BSC-FOPID after [5] in every MSE component: "
        + ("holds" if better.all() else f"holds in {int(better.sum())} of 3 components")
        + f" (ours [{mo[0]:.2e}, {mo[1]:.2e}, {mo[2]:.2e}], after [5]: [{mb[0]:.2e}, {mb[1]:.2e}, {mb[2]:.2e}]; "
        "our 8-shape is the design's x = sin(2 pi t/40), y = 0.5 sin(4 pi t/40), since [5]'s is not available)."
        + ("" if better.all() else f" Likeliest cause: {DYNAMIC_CAUSE} (peak torque {tb:.0f} N m against {to:.0f}).")
    )


def _ablation(md, names, runs):
    md.append("## What the fractional orders add (ablation)\n")
    md.append("| controller | " + " | ".join(TASKS) + " |")
    md.append("|---|" + "---:|" * len(TASKS))
    for name in [OURS, "pid_lqr", "pid_lqr_integer"]:
        if name in names:
            cells = [_pm([r["result"].cost[0] for r in runs[(name, t)]]) for t in TASKS]
            md.append(f"| {_label(name)} | " + " | ".join(cells) + " |")
    md.append(
        "\nWith the paper's order ranges (lambda <= 0.1, mu <= 0.125) D^-lambda and D^mu are close to the "
        "identity, so the fractional controller and the lambda = mu = 0 ablation are nearly the same law; "
        "lambda = mu = 1 is the integer PID.\n"
    )


# --- figures ---------------------------------------------------------------------------


def _figure(n_rows=1, n_cols=1, size=(7, 4.5)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, squeeze=False)
    return fig, axes


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    return path


def _path_axes(ax, run, label, color):
    tr = run["result"].traces
    ax.plot(tr.reference[:, 0], tr.reference[:, 1], color="tab:blue", lw=2, label="reference")
    ax.plot(tr.pose[0, :, 0], tr.pose[0, :, 1], color=color, lw=1.2, ls="--", label=label)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _s_shape_figures(out, ours, paper):
    files = []
    fig, ax = _figure(size=(6, 6))
    _path_axes(ax[0, 0], ours, "ours (tuned)", "tab:red")
    if paper:
        p = paper["result"].traces.pose[0]
        ax[0, 0].plot(p[:, 0], p[:, 1], color="tab:green", lw=1, ls=":", label="paper's gains")
        ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("Fig. 4: S-shape tracking")
    files.append(_save(fig, out / "fig4_path.png"))

    fig, ax = _figure(3, 1, size=(7, 7))
    for k, name in enumerate(["e_x (m)", "e_y (m)", "e_theta (rad)"]):
        for run, lab, style in ((ours, "ours (tuned)", "-"), (paper, "paper's gains", ":")):
            if run:
                tr = run["result"].traces
                ax[k, 0].plot(tr.t, tr.errors[0, :, k], ls=style, label=lab)
        ax[k, 0].set_ylabel(name)
        ax[k, 0].grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("Fig. 5: tracking errors")
    ax[2, 0].set_xlabel("t (s)")
    files.append(_save(fig, out / "fig5_errors.png"))

    fig, ax = _figure(size=(7, 4))
    tr = ours["result"].traces
    ax[0, 0].plot(tr.t, tr.state[0, :, 0], color="tab:red", label="V (m/s)")
    ax[0, 0].plot(tr.t, tr.state[0, :, 1], color="tab:green", label="omega (rad/s)")
    ax[0, 0].plot(tr.t, tr.reference[:, 3], color="k", lw=0.8, ls=":", label="v_d")
    ax[0, 0].plot(tr.t, tr.reference[:, 4], color="grey", lw=0.8, ls=":", label="omega_d")
    ax[0, 0].set_xlabel("t (s)")
    ax[0, 0].grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("Fig. 6: linear and angular velocity (ours, tuned)")
    files.append(_save(fig, out / "fig6_velocities.png"))

    fig, ax = _figure(size=(7, 4))
    ax[0, 0].plot(tr.t, tr.torques[0, :, 0], label="tau_L")
    ax[0, 0].plot(tr.t, tr.torques[0, :, 1], label="tau_R")
    ax[0, 0].set_xlabel("t (s)")
    ax[0, 0].set_ylabel("N m")
    ax[0, 0].grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("Fig. 7: wheel torques (ours, tuned)")
    files.append(_save(fig, out / "fig7_torques.png"))
    return files


def _circle_figures(out, ours, ib):
    fig, ax = _figure(1, 2, size=(10, 5))
    _path_axes(ax[0, 0], ours, "ours", "tab:red")
    ax[0, 0].set_title("(a) LQR-FOPID-IGWO")
    _path_axes(ax[0, 1], ib, "integral backstepping after [11]", "tab:purple")
    ax[0, 1].set_title("(b) after [11]")
    paths = _save(fig, out / "fig8_circle_paths.png")
    fig, ax = _figure(1, 2, size=(10, 4))
    for j, (run, title) in enumerate(((ours, "(a) LQR-FOPID-IGWO"), (ib, "(b) after [11]"))):
        tr = run["result"].traces
        for k, name in enumerate(["e_x (m)", "e_y (m)", "e_theta (rad)"]):
            ax[0, j].plot(tr.t, tr.errors[0, :, k], label=name)
        ax[0, j].set_title(title)
        ax[0, j].set_xlabel("t (s)")
        ax[0, j].grid(alpha=0.3)
        ax[0, j].legend(fontsize=8)
    return [paths, _save(fig, out / "fig9_circle_errors.png")]


def _figure8_figures(out, ours, bsc):
    fig, ax = _figure(1, 2, size=(11, 4.5))
    _path_axes(ax[0, 0], ours, "ours", "tab:red")
    ax[0, 0].set_title("(a) LQR-FOPID-IGWO")
    _path_axes(ax[0, 1], bsc, "BSC-FOPID after [5]", "tab:orange")
    ax[0, 1].set_title("(b) after [5]")
    return [_save(fig, out / "fig10_figure8_paths.png")]
