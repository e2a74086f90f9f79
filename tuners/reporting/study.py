"""The study's report: what ``python -m tuners.study`` writes (docs/design.md#the-rl-study).

* the headline: per budget, the IQM of normalised scores across tasks with its
  stratified-bootstrap interval, method x budget (:mod:`tuners.analysis.scores`);
* the crossovers: the first budget at which each RL method's headline IQM beats
  each other method's (and whether it stays ahead at the larger budgets run);
* per task, the IQM of the final cost with its bootstrap interval, method x budget;
* episodes and wall time to come within 1 %, 5 % and 20 % of the best cost known
  on the task (any method, any budget), at each method's largest budget;
* the tuner's own compute beside the simulator's, per episode;
* the tuned gains on unseen robust scenarios: median mean cost, and its ratio to
  the gains' nominal cost;
* the cells not run, and why; ``study.csv``; the figures (IQM against budget per
  task, performance profiles per budget, anytime ECDFs at the largest budget).
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from pathlib import Path

import numpy as np

from tuners.analysis.landscape import CLUSTER_RTOL
from tuners.analysis.study import (
    TARGET_GAPS,
    CellStats,
    StudyContext,
    cell_stats,
    compute_left,
    compute_per_evaluation,
    compute_per_problem,
    crossovers,
    family_headlines,
    igwo_against_gwo,
    revisions,
    time_to_targets,
    unreferenced_budgets,
)
from tuners.reporting.anytime import plot_anytime
from tuners.reporting.plotting import new_axes, save
from tuners.reporting.scores import plot_profiles
from wmr_gym.atomic import atomic_open, atomic_write

__all__ = ["write_study_report", "write_search_report", "card_lines"]


def _iqm_ci(c: CellStats) -> str:
    point, lo, hi = c.iqm, c.iqm_low, c.iqm_high
    return f"{point:.3e}" + ("" if math.isnan(lo) else f" [{lo:.3e}, {hi:.3e}]")


def _headline_lines(head, ctx: StudyContext) -> list[str]:
    budgets = sorted(head)
    methods = ctx.order({m for per in head.values() for m in per})
    lines = ["| method | " + " | ".join(f"{b:,}" for b in budgets) + " |", "|---|" + "---:|" * len(budgets)]
    for m in methods:
        cells = []
        for b in budgets:
            v = head[b].get(m)
            ci = "" if v is None or math.isnan(v[1]) else f" [{v[1]:.3f}, {v[2]:.3f}]"
            cells.append("-" if v is None else f"{v[0]:.3f}{ci}")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return lines


def _crossover_lines(head, ctx: StudyContext) -> list[str]:
    """RL method x other method: the first budget at which the RL method's headline IQM is lower."""
    found = crossovers(head, ctx)
    others = ctx.order({o for _, o, _, _ in found})
    lines = [
        "The first budget (episodes) at which the row's headline IQM is below the column's; '*': not at every "
        "larger budget run; 'never': at no budget run.",
        "",
        "| RL method | " + " | ".join(others) + " |",
        "|---|" + "---:|" * len(others),
    ]
    table = {(rl, o): (first, stays) for rl, o, first, stays in found}
    for rl in ctx.order({rl for rl, _, _, _ in found}):
        cells = []
        for o in others:
            if o == rl or (rl, o) not in table:
                cells.append("-")
                continue
            first, stays = table[(rl, o)]
            cells.append("never" if first is None else f"{first:,}" + ("" if stays else "*"))
        lines.append(f"| {rl} | " + " | ".join(cells) + " |")
    return lines


def _method_budget_lines(stats: dict, tasks, ctx: StudyContext, cell) -> list[str]:
    """Per task, a method x budget table whose entries are ``cell(CellStats)``."""
    lines = []
    for task in tasks:
        budgets = sorted({b for (t, _, b) in stats if t == task})
        lines += [f"### {task}", "", "| method | " + " | ".join(f"{b:,}" for b in budgets) + " |"]
        lines.append("|---|" + "---:|" * len(budgets))
        for m in ctx.order({mm for (t, mm, _) in stats if t == task}):
            entries = [cell(stats[(task, m, b)]) if (task, m, b) in stats else "-" for b in budgets]
            lines.append(f"| {m} | " + " | ".join(entries) + " |")
        lines.append("")
    return lines


def _final_cost_lines(stats: dict, ctx: StudyContext) -> list[str]:
    tasks = sorted({t for (t, _, _) in stats})
    return _method_budget_lines(stats, tasks, ctx, lambda c: f"{_iqm_ci(c)} (n={c.runs})")


def _target_lines(rows, ctx: StudyContext) -> list[str]:
    ttt = time_to_targets(rows)
    head = " | ".join(f"within {g:.0%}: runs, episodes, s" for g in TARGET_GAPS)
    lines = [f"| task | method | budget | {head} |", "|---|---|---:|" + "---:|" * len(TARGET_GAPS)]
    for (task, method), e in sorted(ttt.items(), key=lambda kv: (kv[0][0], ctx.order([kv[0][1]]))):
        cells = []
        for g in TARGET_GAPS:
            hits, ep, sec = e[g]
            cells.append(f"0/{e['runs']}" if hits == 0 else f"{hits}/{e['runs']}, {ep:,.0f}, {sec:.2f}")
        lines.append(f"| {task} | {method} | {e['budget']:,} | " + " | ".join(cells) + " |")
    return lines


def _compute_lines(rows, ctx: StudyContext) -> list[str]:
    head = "| task | method | tuner | simulator | evaluations | episodes simulated |"
    lines = [head, "|---|---|---:|---:|---:|---:|"]
    for (task, m), (t, s, n, e) in sorted(
        compute_per_evaluation(rows).items(), key=lambda kv: (kv[0][0], ctx.order([kv[0][1]]))
    ):
        lines.append(f"| {task} | {m} | {t:.3f} | {s:.3f} | {n:,} | {e:,} |")
    return lines


def _compute_sections(rows, ctx: StudyContext, planned, missing=()) -> list[str]:
    """The compute per evaluation; then, with ``planned``, per problem (and what the ``missing`` cells need)."""
    lines = ["## Compute per evaluation (ms): the tuner's own and the simulator's", ""]
    lines += ["An evaluation of the robust task simulates its scenarios (episodes) in one batch.", ""]
    per_problem = _problem_compute_lines(rows, planned, missing) if planned else []
    return lines + _compute_lines(rows, ctx) + per_problem


def _problem_compute_lines(rows, planned, missing=()) -> list[str]:
    """Per problem: cells stored of the grid's, their summed wall time, the methods that took most of it, and
    an estimate of the core-hours its missing cells need."""
    lines = [
        "",
        "## Compute per problem",
        "",
        "The cells' own core-seconds summed: the CPU seconds of each cell's tuning where its row recorded them, "
        "else its wall seconds (rows from before rows carried CPU seconds; on a contended machine those are "
        "high). A grid on n cores takes about 1/n of it. Left: the grid's cells not stored yet, at the median "
        "core-seconds per evaluation of the stored cells of the same problem and method (at their largest "
        "stored budget; '?': nothing to estimate from).",
        "",
        "| problem | cells stored | of the grid | core-hours | most of it (share) | left: cells | core-hours (est.) |",
        "|---|---:|---:|---:|---|---:|---:|",
    ]
    per_problem: Counter = Counter()
    for (task, _), n in planned.items():
        per_problem[task] += n
    left = compute_left(rows, missing)
    for task, c in compute_per_problem(rows, per_problem).items():
        top = ", ".join(f"{m} {share:.0%}" for m, share in c.shares[:4]) or "-"
        n, seconds = left.get(task, (0, 0.0))
        lines.append(
            f"| {task} | {c.cells:,} | {c.planned:,} | {c.core_seconds / 3600:.2f} | {top} | {n:,} | "
            f"{_hours(seconds)} |"
        )
    if left:
        known = [(n, s) for n, s in left.values() if not math.isnan(s)]
        cells, seconds = sum(n for n, _ in known), sum(s for _, s in known)
        unknown = sum(n for n, _ in left.values()) - cells
        text = f"Left in all: {cells:,} cells, about {seconds / 3600:.1f} core-hours"
        rest = f", and {unknown:,} cell{'s' * (unknown != 1)} with nothing to estimate from" if unknown else ""
        lines += ["", f"{text}{rest}."]
    return lines


def _hours(seconds: float) -> str:
    return "?" if math.isnan(seconds) else f"{seconds / 3600:.2f}"


def _generalisation_lines(stats: dict, ctx: StudyContext) -> list[str]:
    lines = ["| task | method | budget | runs | nominal cost (median) | unseen mean (median) | unseen / nominal |"]
    lines.append("|---|---|---:|---:|---:|---:|---:|")
    for task in sorted({t for (t, _, _) in stats}):
        for m in ctx.order({mm for (t, mm, _) in stats if t == task}):
            b = max(bb for (t, mm, bb) in stats if t == task and mm == m)
            c = stats[(task, m, b)]
            scores = f"{c.nominal_cost:.3e} | {c.unseen_mean:.3e} | {c.unseen_ratio:.2f}"
            lines.append(f"| {task} | {m} | {b:,} | {c.runs} | {scores} |")
    return lines


def _settings_lines(methods, frozen: bool, ctx: StudyContext) -> list[str]:
    search, first, candidates = ctx.settings["search"], ctx.settings["search_paper"], ctx.settings["candidates"]
    lines = [
        f"Frozen by the search on {search['task']} (`python -m tuners.study --search`); the first search's "
        f"winners (on {first['task']} {first['task_kwargs']}, the paper's box) beside them.",
        "",
        "| method | settings used | first search's | defaults |",
        "|---|---|---|---|",
    ]
    for m in ctx.order(methods):
        used = ctx.settings["frozen"].get(m, {}) if frozen else {}
        old = ctx.settings["frozen_paper"].get(m, "not searched")
        default = candidates[m][0] or "the tuner defaults"
        lines.append(f"| {m} | {used or 'the defaults'} | {old or 'the defaults'} | {default} |")
    return lines


def _problem_lines(tasks, cards, ctx: StudyContext) -> list[str]:
    lines = ["## Problems and their landscape cards", ""]
    lines += [f"- **{t}** ({ctx.family_of(t)}): {ctx.descriptions[t]}" for t in tasks if t in ctx.descriptions]
    shown = [c for c in cards if c.problem in tasks]
    if shown:
        lines += ["", "Multistart L-BFGS-B on forward differences from scrambled-Sobol starts in the unit box "
                  "(`python -m tuners.study --cards`, tuners.analysis.landscape):", "", *card_lines(shown)]  # fmt: skip
    return [*lines, ""]


def write_csv(stats: dict, path: Path) -> None:
    with atomic_open(path) as fh:
        w = csv.writer(fh)
        w.writerow(["task", "method", "budget", "runs", "iqm", "iqm_low", "iqm_high", "median", "tuner_seconds",
                    "sim_seconds", "unseen_mean_median", "diverged_share"])  # fmt: skip
        for (task, m, b), c in sorted(stats.items()):
            w.writerow([task, m, b, c.runs, c.iqm, c.iqm_low, c.iqm_high, c.median, c.tuner_seconds, c.sim_seconds,
                        c.unseen_mean, c.diverged_share])  # fmt: skip


def plot_budgets(stats: dict, task: str, path: Path, ctx: StudyContext) -> Path:
    """IQM of the final cost against the budget, with its bootstrap interval, per method."""
    fig, ax = new_axes()
    for m in ctx.order({mm for (t, mm, _) in stats if t == task}):
        budgets = sorted(b for (t, mm, b) in stats if t == task and mm == m)
        arr = np.array([(b, stats[(task, m, b)].iqm, stats[(task, m, b)].iqm_low, stats[(task, m, b)].iqm_high)
                        for b in budgets])  # fmt: skip
        style = "--" if m in ctx.rl_methods else "-"
        line = ax.plot(arr[:, 0], arr[:, 1], style, marker="o", ms=3, label=m)[0]
        ok = np.isfinite(arr[:, 2])
        if ok.sum() > 1:
            ax.fill_between(arr[ok, 0], arr[ok, 2], arr[ok, 3], color=line.get_color(), alpha=0.12)
    ax.set_xscale("log")
    ax.set_yscale("log")
    return save(fig, ax, path, xlabel="budget (episodes)", ylabel="final cost, IQM [95 % CI]",
                title=f"{task}: cost against budget (RL dashed)")  # fmt: skip


def _left_out_lines(preset, named) -> list[str]:
    """What the named preset holds that this run left out (a cluster's rows, with --scheduler)."""
    parts = []
    for label, mine, full in (("tasks", preset.tasks, named.tasks), ("methods", preset.methods, named.methods),
                              ("budgets", preset.budgets, named.budgets)):  # fmt: skip
        missing = [x for x in full if x not in mine]
        if missing:
            parts.append(f"{label} {', '.join(f'{x:,}' if isinstance(x, int) else x for x in missing)}")
    if not parts:
        return []
    return [
        "## Not in this run",
        "",
        f"The {named.name} preset also holds {'; '.join(parts)}. Its cells are independent: "
        f"`python -m tuners.study --preset {named.name} --cells docs/results/study/cells --resume` runs only "
        "the missing ones (from the committed cells, on a fresh clone too) and merges them back; add "
        "`--scheduler tcp://HOST:8786` to run them on a Dask cluster.",
        "",
    ]


def _partial_lines(rows, family: str, planned, ctx: StudyContext) -> list[str]:
    """The budgets of a family's table that hold only part of their planned cells (a grid landing in pieces)."""
    if not planned:
        return []
    mine = {t for t, _ in planned if family == "overall" or ctx.family_of(t) == family}
    stored = Counter((r.task, r.budget) for r in rows if r.task in mine)
    parts = []
    for b in sorted({b for _, b in planned}):
        want = sum(n for (t, bb), n in planned.items() if bb == b and t in mine)
        have = sum(n for (t, bb), n in stored.items() if bb == b)
        if 0 < have < want:
            parts.append(f"{b:,} ({have:,} of {want:,} cells)")
    return [f"Budgets with only part of their cells stored so far: {'; '.join(parts)}.", ""] if parts else []


def _unreferenced_lines(rows) -> list[str]:
    budgets = unreferenced_budgets(rows)
    if not budgets:
        return []
    listed = ", ".join(f"{b:,}" for b in budgets)
    return [
        f"Random search is not stored on every problem at {listed} episodes: there 1 is the worst stored "
        "method's median, not random search's, so those columns are on a scale of their own.",
        "",
    ]


def _family_lines(heads: dict, rows, ctx: StudyContext, planned=None) -> list[str]:
    """Each family's headline with its crossovers (the overall crossovers have their own section)."""
    lines = []
    for family, head in heads.items():
        problems = sorted({r.task for r in rows if family == "overall" or ctx.family_of(r.task) == family})
        lines += [f"### {family}: {', '.join(problems)}", "", *_headline_lines(head, ctx), ""]
        lines += _partial_lines(rows, family, planned, ctx)
        lines += _unreferenced_lines([r for r in rows if r.task in problems])
        if family != "overall" and any(m in ctx.rl_methods for per in head.values() for m in per):
            lines += [f"Crossovers within {family}:", "", *_crossover_lines(head, ctx), ""]
    return lines


def _igwo_lines(rows) -> list[str]:
    lines = [
        "| problem | budgets where IGWO's IQM is above GWO's (trails) | budgets where it is below |",
        "|---|---|---|",
    ]
    for task, entries in igwo_against_gwo(rows).items():
        trails = [f"{b:,}" for b, a, g in entries if a > g]
        leads = [f"{b:,}" for b, a, g in entries if a < g]
        lines.append(f"| {task} | {', '.join(trails) or 'none'} | {', '.join(leads) or 'none'} |")
    return lines


def _feasibility_lines(stats: dict, ctx: StudyContext) -> list[str]:
    """Share of final points within the limits, per constrained problem, method and budget."""
    limited = sorted({t for (t, _, _), c in stats.items() if c.feasible_share is not None})
    if not limited:
        return []
    lines = ["## Final points within the limits (share of runs)", ""]
    return lines + _method_budget_lines(stats, limited, ctx, lambda c: f"{c.feasible_share:.0%}")


def _divergence_lines(stats: dict, ctx: StudyContext) -> list[str]:
    """Share of final gains that diverge on the nominal task, per problem where any does."""
    tasks = sorted({t for (t, _, _), c in stats.items() if c.diverged_share > 0})
    if not tasks:
        return []
    lines = ["## Final gains that diverge on the nominal task (share of runs)", ""]
    lines += [
        "A diverged run costs the divergence penalty (docs/design.md#cost-and-metrics), the same at every point that "
        "diverges at "
        "the same sample: a plateau on which a population with no point off it gets no signal.",
        "",
    ]
    return lines + _method_budget_lines(stats, tasks, ctx, lambda c: f"{c.diverged_share:.0%}")


def write_study_report(
    rows,
    preset,
    skipped,
    out: Path,
    ctx: StudyContext,
    *,
    wall_time: float,
    frozen: bool,
    named=None,
    cards=(),
    planned=None,
    missing=(),
) -> str:
    """Write report.md, study.csv and the figures of the study's rows to ``out``; return the markdown.

    ``planned``: {(problem, budget): its cells in the grid}, for the compute per problem and the budgets a
    headline holds only part of (left out when None); ``missing``: the grid's cells not stored, as
    (problem, method, budget), for the compute they still need.
    """
    out.mkdir(parents=True, exist_ok=True)
    stats = cell_stats(rows)
    heads = family_headlines(rows, ctx)
    head = heads["overall"]
    lines = [
        *_intro_lines(rows, preset, ctx, wall_time),
        *_problem_lines(preset.tasks, cards, ctx),
        "## Settings",
        "",
        *_settings_lines(preset.methods, frozen, ctx),
        "",
        "## Headline: IQM of normalised scores [95 % stratified-bootstrap CI], per family and overall",
        "",
        "Per (problem, budget), on the log of the final cost (the fitness under limits): 0 = the best any run "
        "found, 1 = random search's median; lower is better. A problem family's table pools its problems.",
        "",
        *_family_lines(heads, rows, ctx, planned),
        "## Crossovers",
        "",
        "Over all the problems of this report.",
        "",
        *_crossover_lines(heads["overall"], ctx),
        "",
        "## IGWO against GWO (IQM of the final cost)",
        "",
        *_igwo_lines(rows),
        "",
    ]
    lines += _feasibility_lines(stats, ctx) + _divergence_lines(stats, ctx)
    lines += ["", "## Final cost per task: IQM [95 % bootstrap CI]", "", *_final_cost_lines(stats, ctx)]
    lines += ["## Episodes and seconds to the targets (median over the runs that reached them)", ""]
    lines += [*_target_lines(rows, ctx), "", *_compute_sections(rows, ctx, planned, missing)]
    lines += ["", f"## The tuned gains on {preset.test_k} unseen robust scenarios (each method's largest budget)", ""]
    lines += [*_generalisation_lines(stats, ctx), ""]
    lines += _left_out_lines(preset, named or preset) + _skipped_lines(skipped)
    text = "\n".join(lines) + "\n"
    atomic_write(out / "report.md", text)
    _write_tables_and_figures(rows, stats, head, out, ctx)
    return text


def _skipped_lines(skipped) -> list[str]:
    """The grid's cells that are not run (below a method's minimum budget, above its cap), and why."""
    if not skipped:
        return []
    return ["## Cells not run", ""] + [f"- {s.method}, {s.task}, {s.budget:,}: {s.reason}" for s in skipped]


def _intro_lines(rows, preset, ctx: StudyContext, wall_time: float) -> list[str]:
    """The title; the grid; the cells stored and their time; the code revisions; the problems not yet run."""
    seeds = ", ".join(f"{preset.seeds_at(b)} at {b:,}" for b in preset.budgets)
    return [
        f"# RL against metaheuristics: the {preset.name} preset",
        "",
        f"Methods {', '.join(preset.methods)}; tasks {', '.join(preset.tasks)} (robust: the S-shape's mean over "
        f"{preset.robust_k} scenarios); budgets {', '.join(f'{b:,}' for b in preset.budgets)} episodes; seeds: "
        f"{seeds}. {len(rows):,} cells stored; this invocation took {wall_time:.0f} s wall; the cells' own tuning "
        f"took {sum(r.core_seconds for r in rows) / 3600:,.1f} core-hours (see Compute per problem).",
        "",
        *(f"- {m} is not in the study: {why}." for m, why in ctx.settings["unavailable"].items()),
        f"Code revisions of these rows: {_revision_text(rows)} (each row's full provenance is in its cells file; "
        "unknown: a row that recorded none; +dirty: the checkout's code had uncommitted changes, but revisions "
        "before 6178ad7 counted the results files a grid rewrites as it runs too, so on their rows +dirty may mean "
        "no more than that).",
        *_missing_lines(rows, preset),
        "",
    ]


def _missing_lines(rows, preset) -> list[str]:
    """The problems of the preset with no stored cell yet (a study that lands in pieces)."""
    have = {r.task for r in rows}
    missing = [t for t in preset.tasks if t not in have]
    return [f"Problems with no stored cell yet: {', '.join(missing)}."] if missing else []


def _revision_text(rows) -> str:
    return "; ".join(f"{rev} ({n} rows)" for rev, n in revisions(rows).items())


def _write_tables_and_figures(rows, stats: dict, head: dict, out: Path, ctx: StudyContext) -> None:
    write_csv(stats, out / "study.csv")
    for task in sorted({r.task for r in rows}):
        plot_budgets(stats, task, out / f"budget_{task}.png", ctx)
        plot_anytime(rows, task, max(r.budget for r in rows if r.task == task), out)
    for budget in sorted(head):
        plot_profiles(rows, budget, out / f"profiles_{budget}.png")


def write_search_report(winners: dict, out: Path, ctx: StudyContext) -> str:
    """The settings search: every candidate's median final cost and the winner (to freeze in study_settings)."""
    out.mkdir(parents=True, exist_ok=True)
    search = ctx.settings["search"]
    task = f"{search['task']} {search['task_kwargs']}"
    lines = [f"# Settings search: {task}, {len(search['seeds'])} seeds, {search['budget']} episodes a run", ""]
    lines += ["| method | candidate | median final cost | |", "|---|---|---:|---|"]
    for m, (won, scored) in winners.items():
        for options, cost in scored:
            lines.append(f"| {m} | {options or 'defaults'} | {cost:.4e} | {'winner' if options == won else ''} |")
    lines += ["", "FROZEN = {", *(f"    {m!r}: {won!r}," for m, (won, _) in winners.items()), "}"]
    text = "\n".join(lines) + "\n"
    atomic_write(out / "search.md", text)
    return text


def card_lines(cards, describe=None) -> list[str]:
    """Landscape cards (:class:`~tuners.analysis.landscape.LandscapeCard`): a markdown table, then their ends."""
    lines = [
        "| problem | d | starts | best end cost | distinct ends | within 1 % | rollouts per descent (median, max) "
        "| diverged | parameters on a bound | label |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for c in cards:
        lines.append(
            f"| {c.problem} | {c.dim} | {c.starts} | {c.best_cost:.4e} | {len(c.clusters)} | {c.share_within:.0%} "
            f"| {c.rollouts_median:.0f}, {c.rollouts_max} | {c.diverged_share:.0%} | {c.on_bounds} of {c.dim} "
            f"| {c.label} |"
        )
    lines += ["", f"Distinct ends: the end costs clustered at {CLUSTER_RTOL:.1%} relative (two ends that close count "
              "once). The best end cost is the best these starts reached, not the problem's optimum: a descent from "
              "another start can end lower.", ""]  # fmt: skip
    for c in cards:
        head = f"- {c.problem}" + (f" ({describe(c.problem)})" if describe else "")
        shown = ", ".join(f"{cost:.3e} x{n}" for cost, n in c.clusters[:8])
        more = f", and {len(c.clusters) - 8} more" if len(c.clusters) > 8 else ""
        lines.append(f"{head}: ends {shown}{more}")
    return lines
