"""Nav2 parameter files of tuned gains, under the names Nav2 reads and with the meaning they had here.

:func:`nav2_files` turns a gains document (``wmrtrack-gains/2``) of a controller that has a Nav2 counterpart
(:data:`NAV2_CONTROLLERS`) into two parameter files:

* ``<node>.nav2.yaml``: ``controller_server: ros__parameters:`` with ``controller_frequency`` (1 / dt) and a
  ``FollowPath`` controller plugin holding only parameters that plugin declares, with Nav2's types;
* ``<node>.base.yaml``: what has no Nav2 counterpart (the base's velocity loop, a cost of our own), for the
  robot's base, its header comment naming each.

``rpp_nav2`` maps to ``nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController``: the list of the
parameters it declares, per distro, is data (``nav2_rpp_parameters.json``: read from Nav2's source by
``tools/nav2_rpp_parameters.py``, with each distro's file and commit), and every written name is checked
against it. ``desired_linear_vel`` is humble's and jazzy's name; rolling reads ``max_linear_vel``.

``mppi`` maps to ``nav2_mppi_controller::MPPIController``'s sampler settings (``model_dt``, ``time_steps``,
``batch_size``, the limits, ``temperature``, ``gamma``, the noise) at the values the gains were tuned at. Its
cost is not Nav2's critics: the file names no critics, and says so ("MPPI sampler, own cost").

The clock-following ``rpp`` has no Nav2 counterpart: its carrot follows the clock (``docs/ros2.md``, "rpp_nav2:
the law Nav2 runs, on the path"), so its gains would not mean in Nav2 what they meant here.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

__all__ = ["DISTROS", "NAV2_CONTROLLERS", "nav2_files", "nav2_texts", "rpp_parameter_list"]

DISTROS = ("humble", "jazzy", "rolling")
RPP_PLUGIN = "nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController"
MPPI_PLUGIN = "nav2_mppi_controller::MPPIController"
#: controller -> the Nav2 plugin it maps to
NAV2_CONTROLLERS = {"rpp_nav2": RPP_PLUGIN, "mppi": MPPI_PLUGIN}
_VELOCITY_LOOP = "the base's velocity loop (one FOPID per channel, on V and omega: kp, ki, kd, lambda, mu)"


@cache
def _rpp_data() -> dict:
    return json.loads((Path(__file__).with_name("nav2_rpp_parameters.json")).read_text(encoding="utf-8"))


def rpp_parameter_list(distro: str) -> dict:
    """{name: {"type", "default"}} of the parameters Nav2's RPP declares on ``distro``, with its source."""
    if distro not in DISTROS:
        raise ValueError(f"unknown Nav2 distro {distro!r}; choose one of {', '.join(DISTROS)}")
    return _rpp_data()["distros"][distro]


def _typed(name: str, value, declared: dict):
    kind = declared[name]["type"]
    if kind == "double":
        return float(value)
    if kind == "bool":
        return bool(value)
    return int(value) if kind == "integer" else value


def _rpp_plugin(gains: dict, distro: str) -> tuple[dict, dict]:
    from wmr_gym.controllers.pursuit_nav2 import NAV2_RPP_PARAMS, Nav2RPPSettings

    listing = rpp_parameter_list(distro)
    declared = listing["parameters"]
    values = {k: gains["parameters"][k] for k in NAV2_RPP_PARAMS}
    # the law clamps as min(max(v t, lo), hi): with lo > hi the lookahead is hi always, which Nav2's std::clamp
    # (undefined for lo > hi) reads the same only with lo = hi
    values["min_lookahead_dist"] = min(values["min_lookahead_dist"], values["max_lookahead_dist"])
    if distro == "rolling":
        values["max_linear_vel"] = values.pop("desired_linear_vel")
    settings = Nav2RPPSettings()
    fixed = {
        "use_velocity_scaled_lookahead_dist": True,
        "use_regulated_linear_velocity_scaling": settings.use_regulated_linear_velocity_scaling,
        "use_cost_regulated_linear_velocity_scaling": False,  # tuned with no costmap: no cost regulation
        "use_rotate_to_heading": settings.use_rotate_to_heading,
        "rotate_to_heading_angular_vel": settings.rotate_to_heading_angular_vel,
        "rotate_to_heading_min_angle": settings.rotate_to_heading_min_angle,
        "max_angular_accel": settings.max_angular_accel,
        "approach_velocity_scaling_dist": settings.approach_velocity_scaling_dist,
        "min_approach_linear_velocity": settings.min_approach_linear_velocity,
        "max_robot_pose_search_dist": settings.max_robot_pose_search_dist,
        "allow_reversing": False,
        "use_interpolation": True,
        "use_fixed_curvature_lookahead": False,
        "stateful": True,
    }
    values.update({k: v for k, v in fixed.items() if k in declared})
    plugin = {"plugin": RPP_PLUGIN, **{k: _typed(k, v, declared) for k, v in values.items()}}
    source = f"{_rpp_data()['source']}, {listing['file']} at {listing['commit']}"
    return plugin, {"source": source}


def _mppi_plugin(gains: dict, settings, dt: float) -> dict:
    p = gains["parameters"]
    return {
        "plugin": MPPI_PLUGIN,
        "motion_model": "DiffDrive",
        "model_dt": float(settings.stride * dt),
        "time_steps": int(settings.horizon),
        "batch_size": int(settings.samples),
        "iteration_count": 1,
        "temperature": float(p["temperature"]),
        "gamma": float(p["gamma"]),
        "vx_std": float(p["vx_std"]),
        "wz_std": float(p["wz_std"]),
        "vx_max": float(settings.vx_max),
        "vx_min": float(settings.vx_min),
        "wz_max": float(settings.wz_max),
        "ax_max": float(settings.ax_max),
        "ax_min": -float(settings.ax_max),
        "az_max": float(settings.az_max),
    }


def _base(gains: dict, node: str, names: tuple[str, ...]) -> dict:
    return {node: {"ros__parameters": {"dt": float(gains["dt"]), **{k: float(gains["parameters"][k]) for k in names}}}}


def nav2_files(gains: dict, node: str, distro: str = "jazzy", mppi_settings=None) -> dict[str, tuple[str, dict]]:
    """{suffix: (header comment, document)} of the Nav2 file and the base's file (module docstring).

    Raises ValueError for a controller with no Nav2 counterpart (naming those that have one) or an unknown
    distro (naming the known ones).
    """
    controller = gains["controller"]
    if controller not in NAV2_CONTROLLERS:
        raise ValueError(
            f"controller {controller!r} has no Nav2 counterpart; those with one: {', '.join(NAV2_CONTROLLERS)}"
            + (" (rpp follows the clock; tune rpp_nav2 for a Nav2 file)" if controller == "rpp" else "")
        )
    if distro not in DISTROS:
        raise ValueError(f"unknown Nav2 distro {distro!r}; choose one of {', '.join(DISTROS)}")
    dt = float(gains["dt"])
    own = [k for k in gains["parameters"] if k.endswith(("_v", "_w"))]
    if controller == "rpp_nav2":
        plugin, meta = _rpp_plugin(gains, distro)
        header = f"Nav2 ({distro}) Regulated Pure Pursuit, tuned by wmrtrack; parameter names from {meta['source']}."
    else:
        from wmr_gym.controllers.mppi import MPPISettings

        plugin = _mppi_plugin(gains, mppi_settings or MPPISettings(), dt)
        own = ["w_position", "w_heading", *own]
        header = (
            f"Nav2 ({distro}) MPPI sampler, own cost: the sampler's settings as tuned by wmrtrack. The cost it was "
            "tuned with is not Nav2's critics (w_position, w_heading: squared position error in m^2 and heading "
            "error in rad^2 against the timed reference); add the critics your robot needs."
        )
    server = {"controller_frequency": 1.0 / dt, "controller_plugins": ["FollowPath"], "FollowPath": plugin}
    nav2 = {"controller_server": {"ros__parameters": server}}
    base_header = (
        f"Parameters of {controller} with no Nav2 counterpart, for the robot's base: {', '.join(own)}. "
        f"The velocity gains are {_VELOCITY_LOOP}, at the period dt, fed by Nav2's cmd_vel."
    )
    return {"nav2": (header, nav2), "base": (base_header, _base(gains, node, tuple(own)))}


def nav2_texts(gains: dict, node: str, distro: str = "jazzy", mppi_settings=None) -> dict[str, str]:
    """{suffix: the file's text} of :func:`nav2_files`: each header as a YAML comment, then the document."""
    import textwrap

    import yaml

    out = {}
    for suffix, (header, body) in nav2_files(gains, node, distro, mppi_settings).items():
        comment = "".join(f"# {line}\n" for line in textwrap.wrap(header, 110))
        out[suffix] = comment + yaml.safe_dump(body, sort_keys=False, default_flow_style=None, width=100)
    return out
