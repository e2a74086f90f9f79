"""Export a tuned controller as C99: ``wmrtrack export c GAINS --out DIR`` (also :func:`export_c`).

The controller of a gains file (:func:`wmr_gym.runtime.load_tracker`) is packed as the compiled loop packs
it (its kinematic and dynamic :class:`~wmr_gym.controllers.base.LawKernel` rows), and those numbers are
written into ``wmr_controller.c`` beside the laws' steps (:mod:`wmr_gym.runtime.c_source`). The API is in
``wmr_controller.h``::

    size_t wmr_controller_size(void);
    int wmr_controller_reset(void *c, const double pose[3]);
    int wmr_controller_step(void *c, double t, const double pose[3], const double velocity[2],
                            const double wheel_speeds[2], const double reference[5], double torque[2]);

The caller passes the reference sample of time t, so the robot's computer needs no spline code:
:func:`write_reference` writes the sampled reference as a C array (``wmr_reference.h``) or a CSV. The memory of
the fractional-order laws is fixed in size (its modes are part of the constants). ``precision="float"`` writes
single precision throughout (its deviation is measured in ``tests/test_c_export.py``).

Covered: the controllers whose two laws have a C version (:data:`C_CONTROLLERS`); another is refused with a
message naming those.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from wmr_gym.atomic import atomic_write
from wmr_gym.runtime.c_source import DYNAMIC, HEADER, KINEMATIC, NEEDS, PIECES, PRELUDE, SOURCE
from wmr_gym.runtime.tracker import Tracker, load_tracker

__all__ = ["C_CONTROLLERS", "export_c", "main", "write_reference"]

#: The controllers with a C version (their kinematic and dynamic laws both have one).
C_CONTROLLERS = ("lqr_fopid", "pid_lqr", "pid_lqr_integer", "bsc_fopid")
#: The C spelling of the elementary functions, by precision.
_MATH = {
    "double": {"real": "double", "cos": "cos", "sin": "sin", "atan": "atan", "exp": "exp", "fmod": "fmod"},
    "float": {"real": "float", "cos": "cosf", "sin": "sinf", "atan": "atanf", "exp": "expf", "fmod": "fmodf"},
}


def _numbers(a: np.ndarray) -> str:
    """A C initialiser of doubles that round-trip (17 significant digits)."""
    values = np.asarray(a, dtype=float).ravel()
    return ", ".join(repr(float(v)) for v in values) if values.size else "0.0"


def _kernels(trk: Tracker):
    ctrl = trk.problem.build(trk.gains.params[None, :])
    pair = ctrl.kernels(dt=trk.dt, horizon=trk.n_steps * trk.dt, x=np.zeros((1, 4)))
    names = None if pair is None else tuple(k.step.__name__ for k in pair)
    if pair is None or names[0] not in KINEMATIC or names[1] not in DYNAMIC:
        raise ValueError(
            f"controller {trk.gains.controller!r} has no C version; these have one: {', '.join(C_CONTROLLERS)}"
        )
    return pair, names


def c_sources(trk: Tracker, *, precision: str = "double", gains_name: str = "gains.yaml") -> dict[str, str]:
    """``{"wmr_controller.h": ..., "wmr_controller.c": ...}`` of a tracker's controller."""
    if precision not in _MATH:
        raise ValueError(f"precision must be one of {sorted(_MATH)}, got {precision!r}")
    (kin, dyn), (kin_name, dyn_name) = _kernels(trk)
    math = _MATH[precision]
    sizes = {
        "kin_p_len": kin.params.shape[1],
        "kin_s_len": max(kin.state.shape[1], 1),
        "dyn_p_len": dyn.params.shape[1],
        "dyn_s_len": max(dyn.state.shape[1], 1),
    }
    fields = {
        **math,
        **sizes,
        "controller": trk.gains.controller,
        "gains": gains_name,
        "format": trk.gains.doc["format"],
        "dt": trk.dt,
        "limit": repr(trk.torque_limit) if np.isfinite(trk.torque_limit) else "1e300 /* no limit */",
        "kin_p": _numbers(kin.params[0]),
        "kin_s": _numbers(kin.state[0]),
        "dyn_p": _numbers(dyn.params[0]),
        "dyn_s": _numbers(dyn.state[0]),
    }
    pieces = [name for name in PIECES if name in NEEDS[kin_name] + NEEDS[dyn_name]]
    body = PRELUDE + "".join(PIECES[p] for p in pieces) + KINEMATIC[kin_name] + DYNAMIC[dyn_name] + SOURCE
    return {"wmr_controller.h": HEADER.format(**fields), "wmr_controller.c": body.format(**fields)}


def write_reference(trk: Tracker, path: str | Path) -> Path:
    """The tracker's reference sampled every period, as ``wmr_reference.h`` (a C array, by the file's suffix
    ``.h``) or a CSV ``t,x_r,y_r,theta_r,v_r,omega_r``."""
    path = Path(path)
    t = np.arange(trk.n_steps) * trk.dt
    table = np.stack([trk.reference(float(tk)) for tk in t])
    if path.suffix == ".h":
        rows = ",\n".join("    {" + _numbers(r) + "}" for r in table)
        text = (
            f"/* The reference of {trk.gains.controller} sampled every {trk.dt!r} s: row k is t = k * WMR_DT. */\n"
            f"#define WMR_REFERENCE_ROWS {len(table)}\n"
            f"static const double WMR_REFERENCE[WMR_REFERENCE_ROWS][5] = {{\n{rows}\n}};\n"
        )
    else:
        text = "t,x_r,y_r,theta_r,v_r,omega_r\n" + "".join(
            f"{float(tk)!r}," + ",".join(repr(float(v)) for v in r) + "\n" for tk, r in zip(t, table, strict=True)
        )
    return atomic_write(path, text)


def export_c(gains_path: str | Path, out: str | Path, *, precision: str = "double", reference: str = "h") -> list[Path]:
    """Write ``wmr_controller.h``, ``wmr_controller.c`` and the reference (``wmr_reference.h`` or ``.csv``) of a
    gains file into ``out``; the paths written. ValueError for a controller with no C version."""
    trk = load_tracker(gains_path)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [atomic_write(out / name, text) for name, text in c_sources(trk, precision=precision).items()]
    if reference:
        files.append(write_reference(trk, out / f"wmr_reference.{reference}"))
    return files


def export_nav2(gains: str | Path, out: str | Path, *, distro: str = "jazzy", node: str = "wmr_tracker") -> list[Path]:
    """Write ``<node>.nav2.yaml`` and ``<node>.base.yaml`` of a gains file (:func:`wmr_gym.ros.nav2.nav2_files`);
    ValueError for a controller with no Nav2 counterpart (naming those with one)."""
    from wmr_gym.atomic import atomic_write
    from wmr_gym.ros.nav2 import nav2_texts
    from wmr_gym.runtime.gains_file import read_gains

    texts = nav2_texts(read_gains(gains).doc, node, distro)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    return [atomic_write(folder / f"{node}.{suffix}.yaml", text) for suffix, text in texts.items()]


def main(argv=None) -> int:
    """``wmrtrack export c GAINS --out DIR [--float] [--reference h|csv|none]``, or ``export nav2 GAINS --out DIR``."""
    p = argparse.ArgumentParser(prog="wmrtrack export", description="Export tuned gains as code a robot runs.")
    p.add_argument("target", choices=["c", "nav2"], help="c: C99 (no heap, math.h only); nav2: Nav2's parameter files")
    p.add_argument("gains", help="the gains.yaml that wmrtrack tune wrote")
    p.add_argument("--out", required=True, help="the folder to write into")
    p.add_argument("--float", action="store_true", help="c: single precision (default: double)")
    p.add_argument("--reference", choices=["h", "csv", "none"], default="h", help="c: the sampled reference's form")
    p.add_argument("--distro", choices=["humble", "jazzy", "rolling"], default="jazzy", help="nav2: the distro")
    p.add_argument("--node", default="wmr_tracker", help="nav2: the files' node name")
    args = p.parse_args(argv)
    try:
        if args.target == "nav2":
            files = export_nav2(args.gains, args.out, distro=args.distro, node=args.node)
            print(f"wrote {', '.join(f.name for f in files)} to {args.out}/")
            return 0
        files = export_c(
            args.gains,
            args.out,
            precision="float" if args.float else "double",
            reference="" if args.reference == "none" else args.reference,
        )
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {', '.join(f.name for f in files)} to {args.out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
