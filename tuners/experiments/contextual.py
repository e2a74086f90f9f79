"""Gain policies that generalise: ``python -m tuners.contextual [--quick]``.

PPO learns a *policy* that maps a context (trajectory family, speed, size,
payload; ``WMRTrack-v0`` with ``contexts=...``) to gains, on the training split.
On held-out contexts it is compared with

* the policy's one-shot gains (one episode per new task, no tuning);
* IGWO tuned per task, at several budgets (episodes per new task);
* fixed gains tuned once by IGWO on the nominal S-shape, reused everywhere;
* the paper's published gains (no tuning at all).

The table reports each method's mean and median cost over the held-out tasks
and the episodes it spent in all (training or tuning plus evaluation), so the
amortisation is visible: the policy pays once, per-task tuning pays per task.
Each of them is a cell of the shared store (``contextual.sqlite``: ``--resume``,
``--fresh``, ``--jobs``): the policy's training, one per-task tuning per held-out
task and budget, the nominal tuning; an interrupted run goes on where it stopped.
Writes ``results.csv``, ``results.md``, ``amortisation.png`` and
``per_context.csv`` to ``--out`` (default ``runs/contextual``).
"""

from __future__ import annotations

import argparse
import csv
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tuners.contract.base import EvaluationBudget
from tuners.contract.registry import make_tuner
from tuners.contract.rng import preserved_global_rngs
from tuners.harness import experiment as driver
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.provenance import provenance
from tuners.harness.rows import LeaderboardRow, cell_key, make_row
from wmr_gym.atomic import atomic_open, atomic_write


def train_policy(
    *,
    episodes: int,
    seed: int,
    sim: dict,
    contexts,
    n_envs: int = 16,
    n_steps: int = 8,
    progress: bool = False,
):
    """PPO on the training contexts; returns (model, episodes used)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from tuners.algorithms.one_step_env import SB3VecEnvAdapter
    from tuners.algorithms.rewards import ShapedReward
    from wmr_gym.envs import WMRTrackVectorEnv

    venv = WMRTrackVectorEnv(n_envs, contexts=contexts, split="train", sim=sim)
    budget = EvaluationBudget(episodes)
    adapter = SB3VecEnvAdapter(ShapedReward(venv, "log"), budget, point_key="gains")
    rollout = n_envs * n_steps
    with preserved_global_rngs():
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            model = PPO(
                "MlpPolicy",
                adapter,
                n_steps=n_steps,
                batch_size=min(64, rollout),
                n_epochs=10,
                learning_rate=3e-4,
                gamma=0.0,
                gae_lambda=1.0,
                ent_coef=0.0,
                policy_kwargs={"net_arch": [64, 64], "log_std_init": -0.7},
                seed=seed,
                device="cpu",
                verbose=0,
            )

            class Stop(BaseCallback):
                def _on_step(self) -> bool:
                    return not adapter.exhausted

            model.learn(total_timesteps=(episodes // rollout) * rollout, callback=Stop(), progress_bar=False)
        finally:
            torch.set_num_threads(threads)
    return model, budget.used


def _policy_gains(model, contexts, bounds) -> np.ndarray:
    from wmr_gym.gains import action_to_gains

    obs = np.stack([c.features() for c in contexts])
    with preserved_global_rngs():
        actions, _ = model.predict(obs, deterministic=True)
    return action_to_gains(np.clip(actions, -1, 1), bounds)


def _objective(context, sim):
    from wmr_gym import make_objective

    return make_objective(context.task(), plant=context.plant(), sim=sim)


@dataclass(frozen=True)
class ContextualCell:
    """One piece of the experiment: the policy's training (``policy``), IGWO on held-out task ``task_index`` at
    ``budget`` (``per_task``), or IGWO on the nominal S-shape (``nominal``); ``config`` is the run's settings."""

    kind: str
    seed: int
    budget: int
    config: tuple[tuple[str, object], ...]
    task_index: int = -1

    @property
    def tuner(self) -> str:  # the runner's progress bar names it
        return "ppo" if self.kind == "policy" else "igwo"

    @property
    def key(self) -> str:
        options = {"kind": self.kind, "task_index": self.task_index, **dict(self.config)}
        return cell_key(self.tuner, "contexts", self.seed, self.budget, options)


def _held_out(config: dict):
    from wmr_gym.tasks.contexts import ContextDistribution

    dist = ContextDistribution(seed=config["context_seed"])
    return dist, list(dist.split("test"))[: config["tasks"]]


def run_contextual_cell(cell: ContextualCell, progress=None) -> LeaderboardRow:
    """Run one cell; its row's extra holds the held-out costs it produced."""
    from types import SimpleNamespace

    from wmr_gym import make_objective

    config = dict(cell.config)
    sim = {"dt": config["dt"]}
    dist, held_out = _held_out(config)
    t0 = time.perf_counter()
    if cell.kind == "policy":
        model, used = train_policy(episodes=cell.budget, seed=cell.seed, sim=sim, contexts=dist)
        gains = _policy_gains(model, held_out, make_objective("s_shape", sim=sim).bounds)
        costs = [float(_objective(c, sim)(g[None])[0]) for c, g in zip(held_out, gains, strict=True)]
        found = SimpleNamespace(best_x=gains[0], best_cost=min(costs), evaluations=used, budget=cell.budget,
                                wall_time=time.perf_counter() - t0, history=[])  # fmt: skip
        extra = {"costs": costs, "tuning_episodes": used}
    elif cell.kind == "per_task":
        obj = _objective(held_out[cell.task_index], sim)
        tuner = make_tuner("igwo", seed=cell.seed + cell.task_index, population=min(20, cell.budget))
        found = tuner.minimize(obj, obj.bounds, cell.budget, progress=progress)
        extra = {"costs": [float(found.best_cost)], "tuning_episodes": 0}
    else:
        nominal = make_objective("s_shape", sim=sim)
        found = make_tuner("igwo", seed=cell.seed, population=20).minimize(nominal, nominal.bounds, cell.budget)
        costs = [float(_objective(c, sim)(found.best_x[None])[0]) for c in held_out]
        extra = {"costs": costs, "tuning_episodes": found.evaluations}
    options = {"kind": cell.kind, "task_index": cell.task_index, **dict(cell.config)}
    return make_row(found, tuner=cell.tuner, task="contexts", seed=cell.seed, options=options, extra=extra,
                    provenance=provenance())  # fmt: skip


def contextual_cells(args) -> list[ContextualCell]:
    config = (("context_seed", args.context_seed), ("dt", args.dt), ("tasks", args.tasks))
    cells = [ContextualCell("policy", args.seed, args.episodes, config)]
    cells += [ContextualCell("per_task", args.seed, b, config, i) for b in args.budgets for i in range(args.tasks)]
    return [*cells, ContextualCell("nominal", args.seed, args.nominal_budget, config)]


def tables(args, cells: list[ContextualCell], stored: dict[str, LeaderboardRow]) -> tuple[list[dict], list[list], int]:
    """(results rows, per-context rows, held-out tasks) of the stored cells, printing each method's line."""
    from wmr_gym import PAPER_GAINS

    config = dict(cells[0].config)
    _, held_out = _held_out(config)
    m = len(held_out)
    rows: list[dict] = []
    per_context: list[list] = []

    def record(method, tuning, per_task, costs):
        costs = np.asarray(costs, dtype=float)
        rows.append({"method": method, "tuning_episodes": int(tuning), "episodes_per_new_task": int(per_task),
                     "total_episodes": int(tuning + per_task * m), "mean_cost": float(costs.mean()),
                     "median_cost": float(np.median(costs))})  # fmt: skip
        per_context.extend([[method, i, held_out[i].family, float(c)] for i, c in enumerate(costs)])
        print(
            f"  {method:<28} total episodes {rows[-1]['total_episodes']:>6}  mean cost {costs.mean():.4e}", flush=True
        )

    policy = stored[cells[0].key]
    record("PPO policy, one shot", policy.extra["tuning_episodes"], 1, policy.extra["costs"])
    for budget in args.budgets:
        costs = [stored[c.key].extra["costs"][0] for c in cells if c.kind == "per_task" and c.budget == budget]
        record(f"IGWO per task, {budget} ep", 0, budget, costs)
    nominal = stored[cells[-1].key]
    record("IGWO on nominal S-shape", nominal.extra["tuning_episodes"], 1, nominal.extra["costs"])
    sim = {"dt": args.dt}
    record("paper's gains", 0, 1, [_objective(c, sim)(PAPER_GAINS[None])[0] for c in held_out])
    return rows, per_context, m


def _write(out: Path, rows, per_context, m) -> None:
    out.mkdir(parents=True, exist_ok=True)
    keys = list(rows[0])
    with atomic_open(out / "results.csv") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    with atomic_open(out / "per_context.csv") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "context", "family", "cost"])
        w.writerows(per_context)
    md = [f"Held-out contexts: {m}. Costs are MSE sums (m^2, m^2, rad^2) on each held-out task.\n"]
    md.append("| method | tuning episodes | episodes per new task | total episodes | mean cost | median cost |")
    md.append("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        md.append(
            f"| {r['method']} | {r['tuning_episodes']} | {r['episodes_per_new_task']} | {r['total_episodes']} | "
            f"{r['mean_cost']:.4e} | {r['median_cost']:.4e} |"
        )
    atomic_write(out / "results.md", "\n".join(md) + "\n")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    igwo = [r for r in rows if r["method"].startswith("IGWO per task")]
    ax.plot([r["total_episodes"] for r in igwo], [r["mean_cost"] for r in igwo], "o-", label="IGWO per task")
    for r in rows:
        if r not in igwo:
            ax.plot(r["total_episodes"], r["mean_cost"], "s", ms=8, label=r["method"])
    ax.set_xscale("symlog", linthresh=10)
    ax.set_yscale("log")
    ax.set_xlabel(f"total episodes spent for {m} held-out tasks")
    ax.set_ylabel("mean cost on the held-out tasks")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "amortisation.png")


class Contextual(Experiment):
    """Gain policies against per-task tuning (module docstring)."""

    prog = "python -m tuners.contextual"
    description = __doc__.splitlines()[0]
    store_name = "contextual.sqlite"
    default_out = "runs/contextual"
    dask = False
    runner = staticmethod(run_contextual_cell)

    def add_arguments(self, p: argparse.ArgumentParser) -> None:
        p.add_argument("--quick", action="store_true", help="tiny budgets (a pipeline check)")
        p.add_argument("--episodes", type=int, default=None, help="PPO training episodes (None: 4096; --quick 128)")
        p.add_argument("--tasks", type=int, default=None, help="held-out tasks to evaluate (None: 12; --quick 3)")
        p.add_argument("--budgets", default=None, help="IGWO per-task budgets (None: 25,100,400; --quick 10,20)")
        p.add_argument(
            "--nominal-budget", type=int, default=None, help="IGWO budget on the nominal task (None: 400; --quick 20)"
        )
        p.add_argument("--dt", type=float, default=None, help="control period, s (None: 0.02; --quick 0.1)")
        p.add_argument("--seed", type=int, default=0, help="seed of PPO and of the per-task tuners")
        p.add_argument("--context-seed", type=int, default=0, help="seed of the context pool and its split")

    def configure(self, p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
        """Fill in the defaults (an explicit value wins, 0 included) and check the flags."""

        def given(value, quick, full):
            return value if value is not None else (quick if args.quick else full)

        args.episodes, args.tasks = given(args.episodes, 128, 4096), given(args.tasks, 3, 12)
        try:
            args.budgets = [int(b) for b in given(args.budgets, "10,20", "25,100,400").split(",")]
        except ValueError:
            p.error(f"--budgets must be comma-separated integers, got {args.budgets!r}")
        args.nominal_budget, args.dt = given(args.nominal_budget, 20, 400), given(args.dt, 0.1, 0.02)
        if min(args.budgets) < 1 or args.episodes < 2 or args.tasks < 1 or args.nominal_budget < 1:
            p.error("budgets, --episodes (>= 2), --tasks and --nominal-budget must be positive")
        if not 0 < args.dt <= 0.5:
            p.error(f"--dt must be in (0, 0.5] s, got {args.dt}")
        if args.seed < 0 or args.context_seed < 0:
            p.error("--seed and --context-seed must be >= 0")

    def cells(self, args: argparse.Namespace, plan) -> list[ContextualCell]:
        return contextual_cells(args)

    def report(self, args: argparse.Namespace, plan, cells, finished: Finished) -> None:
        """results.csv, results.md, per_context.csv and amortisation.png."""
        rows, per_context, m = tables(args, cells, finished.rows)
        print(f"done in {finished.wall_time:.1f} s")
        _write(finished.out, rows, per_context, m)


EXPERIMENT = Contextual()
STORE_NAME = Contextual.store_name


def parse_args(argv=None) -> argparse.Namespace:
    """The flags, defaults filled in (an explicit value wins, 0 included); bad input exits 2 before any work."""
    return driver.parse(EXPERIMENT, argv)[0]


def main(argv=None) -> int:
    return driver.main(EXPERIMENT, argv)


if __name__ == "__main__":
    raise SystemExit(main())
