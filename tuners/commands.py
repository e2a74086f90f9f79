"""``wmrtrack``: one console script, one subcommand per command (``wmrtrack tune FILE``, ``wmrtrack compare``...).

Each subcommand hands its arguments to the command's own ``main`` (the same as ``python -m tuners.<name>``),
imported only when it runs, so ``wmrtrack --help`` is quick and a command whose extra is missing does not stop
the others. The table names modules as strings: this entry point sits above every room of the layout
(``docs/architecture.md``), and ``reproduce`` lives in :mod:`baselines`, which imports :mod:`tuners`.
"""

from __future__ import annotations

import difflib
import importlib
import sys

from tuners.experiments import COMMANDS as _EXPERIMENT_COMMANDS

__all__ = ["COMMANDS", "main"]

#: subcommand -> the module whose ``main(argv)`` runs it
COMMANDS: dict[str, str] = {
    **{name: f"tuners.experiments.{name}" for name in _EXPERIMENT_COMMANDS},
    "reproduce": "baselines.reproduce",
    "bench": "wmr_gym.bench",
    "export": "wmr_gym.runtime.c_export",
    "score": "wmr_gym.runtime.score",
}
_HELP = {
    "tune": "tune one robot from a problem file: gains.yaml, a ROS 2 file, a report, a verdict",
    "compare": "equal-budget comparison of tuners across seeds and tasks (the leaderboard)",
    "study": "the RL-vs-metaheuristics study: presets of tasks x budgets x seeds",
    "limits": "tuned cost against torque (or force) limits",
    "pareto": "cost against peak torque: the Pareto front",
    "robust": "tuning over sampled plants (mean or CVaR)",
    "contextual": "one policy for a family of tasks",
    "bbob": "the tuners on the BBOB benchmark functions",
    "transfer": "gains tuned on one plant, run on the others",
    "which": "which controller for my robot: cost, robustness and compute, at 5 N m",
    "refine": "refine tuned gains on the robot in tens of trials: init, ask, tell, best, status",
    "refine_bench": "refinement methods on stand-in MuJoCo robots: cost after 5, 10, 20 trials, gap closed",
    "reproduce": "the paper's tables and figures, with its baselines",
    "bench": "the simulator's speed, and its accuracy against solve_ivp",
    "export": "export tuned gains as C99 code a robot runs (wmrtrack export c GAINS --out DIR)",
    "score": "score a run recorded on the robot (rosbag2 or CSV) against its gains file, with the simulator's cost",
}


def _usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: wmrtrack COMMAND [ARGS...]   (wmrtrack COMMAND --help for its flags)", "", "commands:"]
    lines += [f"  {name:<{width}}  {_HELP.get(name, '')}" for name in COMMANDS]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run ``wmrtrack COMMAND ARGS...``; an unknown command lists the real ones and exits 2."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(_usage())
        return 0 if args else 2
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        close = difflib.get_close_matches(name, list(COMMANDS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        print(f"wmrtrack: unknown command {name!r}{hint}\n\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name])
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
