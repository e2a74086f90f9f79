"""Nav2 parameter files: only names Nav2's plugins declare, with Nav2's types, and the meaning they had here."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from wmr_gym import controller_spec, make_problem
from wmr_gym.controllers.mppi import MPPISettings
from wmr_gym.ros.nav2 import DISTROS, NAV2_CONTROLLERS, nav2_files, rpp_parameter_list
from wmr_gym.runtime.gains_file import gains_document

DATA = Path(__file__).resolve().parents[1] / "wmr_gym" / "ros" / "nav2_rpp_parameters.json"
PY_TYPE = {"double": float, "bool": bool, "integer": int, "string": str}


def _gains(controller: str) -> dict:
    problem = make_problem(controller=controller, task="circle")
    return gains_document(problem, np.asarray(controller_spec(controller).default))


def test_the_carried_parameter_lists_name_their_source_and_revision():
    doc = json.loads(DATA.read_text(encoding="utf-8"))
    assert doc["source"] == "https://github.com/ros-navigation/navigation2"
    for distro in DISTROS:
        d = doc["distros"][distro]
        assert re.fullmatch(r"[0-9a-f]{40}", d["commit"]) and d["file"].startswith("nav2_regulated_pure_pursuit")
        assert {"lookahead_time", "min_lookahead_dist", "regulated_linear_scaling_min_speed"} <= set(d["parameters"])
    assert doc["distros"]["rolling"]["parameters"]["desired_linear_vel"]["deprecated"] == "max_linear_vel"


@pytest.mark.parametrize("distro", DISTROS)
def test_the_rpp_file_holds_only_what_nav2_declares_with_its_types(distro):
    gains = _gains("rpp_nav2")
    _, doc = nav2_files(gains, "robot", distro)["nav2"]
    server = doc["controller_server"]["ros__parameters"]
    assert server["controller_frequency"] == pytest.approx(1.0 / gains["dt"])
    assert server["controller_plugins"] == ["FollowPath"]
    plugin = dict(server["FollowPath"])
    assert plugin.pop("plugin") == NAV2_CONTROLLERS["rpp_nav2"]
    declared = rpp_parameter_list(distro)["parameters"]
    assert set(plugin) <= set(declared), set(plugin) - set(declared)
    for name, value in plugin.items():
        assert type(value) is PY_TYPE[declared[name]["type"]], (name, value)
    speed = "max_linear_vel" if distro == "rolling" else "desired_linear_vel"
    assert plugin[speed] == gains["parameters"]["desired_linear_vel"]
    assert "desired_linear_vel" not in plugin if distro == "rolling" else "max_linear_vel" not in plugin
    assert plugin["use_velocity_scaled_lookahead_dist"] is True  # without it Nav2 ignores lookahead_time
    for name in ("lookahead_time", "min_lookahead_dist", "max_lookahead_dist", "regulated_linear_scaling_min_radius"):
        assert plugin[name] == gains["parameters"][name]


def test_the_parameters_with_no_nav2_counterpart_go_to_the_bases_file_named_in_its_comment():
    gains = _gains("rpp_nav2")
    header, doc = nav2_files(gains, "robot")["base"]
    params = doc["robot"]["ros__parameters"]
    velocity = [k for k in gains["parameters"] if k.endswith(("_v", "_w"))]
    assert set(params) == {"dt", *velocity}
    assert all(name in header for name in velocity)


def test_the_mppi_file_writes_the_sampler_it_was_tuned_with_and_says_the_cost_is_its_own():
    gains = _gains("mppi")
    header, doc = nav2_files(gains, "robot", "jazzy")["nav2"]
    plugin = doc["controller_server"]["ros__parameters"]["FollowPath"]
    st = MPPISettings()
    assert plugin["model_dt"] == pytest.approx(st.stride * gains["dt"]) and plugin["time_steps"] == st.horizon
    assert plugin["batch_size"] == st.samples and plugin["vx_max"] == st.vx_max and plugin["ax_min"] == -st.ax_max
    for name in ("temperature", "gamma", "vx_std", "wz_std"):
        assert plugin[name] == gains["parameters"][name]
    assert "critics" not in plugin and "MPPI sampler, own cost" in header and "rad^2" in header
    base_header, _ = nav2_files(gains, "robot")["base"]
    assert "w_position" in base_header and "w_heading" in base_header


def test_a_controller_with_no_nav2_counterpart_is_refused_naming_those_with_one():
    with pytest.raises(ValueError, match="rpp_nav2, mppi"):
        nav2_files(_gains("lqr_fopid"), "robot")
    with pytest.raises(ValueError, match="follows the clock; tune rpp_nav2"):
        nav2_files(_gains("rpp"), "robot")
    with pytest.raises(ValueError, match="humble, jazzy, rolling"):
        nav2_files(_gains("rpp_nav2"), "robot", "iron")


def test_the_written_files_parse_as_yaml_with_their_comment(tmp_path):
    header, doc = nav2_files(_gains("rpp_nav2"), "robot")["nav2"]
    text = "".join(f"# {line}\n" for line in header.split("\n")) + yaml.safe_dump(doc)
    assert yaml.safe_load(text) == doc


def test_a_minimum_lookahead_above_the_maximum_is_written_equal_to_it_the_law_meaning_the_same():
    gains = _gains("rpp_nav2")
    gains["parameters"].update(min_lookahead_dist=0.75, max_lookahead_dist=0.5)
    plugin = nav2_files(gains, "robot")["nav2"][1]["controller_server"]["ros__parameters"]["FollowPath"]
    assert plugin["min_lookahead_dist"] == plugin["max_lookahead_dist"] == 0.5


def test_export_nav2_writes_the_files_of_a_gains_file_and_refuses_one_with_no_counterpart(tmp_path):
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    cmd = [sys.executable, "-m", "tuners.commands", "export", "nav2"]
    done = subprocess.run([*cmd, str(root / "examples/output/rpp_nav2/gains.yaml"), "--out", str(tmp_path),
                           "--distro", "humble"], capture_output=True, text=True, cwd=root)  # fmt: skip
    assert done.returncode == 0, done.stderr
    plugin = yaml.safe_load((tmp_path / "wmr_tracker.nav2.yaml").read_text())["controller_server"]["ros__parameters"]
    assert set(plugin["FollowPath"]) - {"plugin"} <= set(rpp_parameter_list("humble")["parameters"])
    refused = subprocess.run([*cmd, str(root / "examples/output/lqr_fopid/gains.yaml"), "--out", str(tmp_path / "x")],
                             capture_output=True, text=True, cwd=root)  # fmt: skip
    assert refused.returncode == 2 and "those with one: rpp_nav2, mppi" in refused.stderr
    assert not (tmp_path / "x").exists()
