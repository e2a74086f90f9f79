"""Extract the parameters Nav2's Regulated Pure Pursuit declares, per distro, into
``wmr_gym/ros/nav2_rpp_parameters.json`` (the data that :mod:`wmr_gym.ros.nav2` holds its files to).

Reads a checkout of ros-navigation/navigation2 (the branches ``humble``, ``jazzy`` and ``main`` for rolling):
``nav2_regulated_pure_pursuit_controller/src/parameter_handler.cpp`` where it exists, else the controller's
``regulated_pure_pursuit_controller.cpp`` (humble declares its parameters there). Each declaration gives the
name and the default; the default's literal gives the type (a ``1.0`` is a double, ``true`` a bool). A
default that is a call (``getCostmapMaxExtent()``) is recorded as a double with no default.

    python tools/nav2_rpp_parameters.py /path/to/navigation2   # a git checkout (git show reads the branches)
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

BRANCHES = {"humble": "humble", "jazzy": "jazzy", "rolling": "main"}
PACKAGE = "nav2_regulated_pure_pursuit_controller/src"
OUT = Path(__file__).resolve().parents[1] / "wmr_gym" / "ros" / "nav2_rpp_parameters.json"

# humble/jazzy: declare_parameter_if_not_declared(node, plugin_name_ + ".x", rclcpp::ParameterValue(v));
_OLD = re.compile(r'plugin_name_\s*\+\s*"\.(\w+)"\s*,\s*rclcpp::ParameterValue\(\s*([^;]*?)\)\s*\)\s*;', re.S)
# rolling: declare_or_get_parameter(plugin_name_ + ".x", v);
_NEW = re.compile(r'declare_or_get_parameter\(\s*plugin_name_\s*\+\s*"\.(\w+)"\s*,\s*([^;]*?)\)\s*;', re.S)
_VAR = re.compile(r'const std::string (\w+) = plugin_name_ \+ "\.(\w+)";')


def _value(literal: str) -> tuple[str, object]:
    text = literal.strip()
    if text in ("true", "false"):
        return "bool", text == "true"
    if re.fullmatch(r"-?\d+\.\d*(e-?\d+)?", text):
        return "double", float(text)
    if re.fullmatch(r"-?\d+", text):
        return "integer", int(text)
    if text.startswith('"'):
        return "string", text.strip('"')
    return "double", None  # a computed default (the costmap's extent)


def _show(repo: Path, rev: str, path: str) -> str | None:
    run = subprocess.run(["git", "-C", str(repo), "show", f"{rev}:{path}"], capture_output=True, text=True)
    return run.stdout if run.returncode == 0 else None


def parameters(repo: Path, branch: str) -> dict:
    """The declared parameters of one branch: {name: {"type", "default"}}, with the file and commit."""
    commit = subprocess.run(
        ["git", "-C", str(repo), "rev-parse", branch], capture_output=True, text=True, check=True
    ).stdout.strip()
    for name in ("parameter_handler.cpp", "regulated_pure_pursuit_controller.cpp"):
        text = _show(repo, branch, f"{PACKAGE}/{name}")
        if text is None:
            continue
        found = {m[1]: _value(m[2]) for m in (*_OLD.finditer(text), *_NEW.finditer(text))}
        # rolling names the speed through variables: new_name = plugin_name_ + ".max_linear_vel"
        for var, pname in _VAR.findall(text):
            for m in re.finditer(rf"declare_or_get_parameter\(\s*{var}\s*,\s*([^;]*?)\)\s*;", text):
                found[pname] = _value(m[1])
        if found:
            params = {k: {"type": t, "default": v} for k, (t, v) in found.items()}
            if "max_linear_vel" in params:  # rolling reads the deprecated name first (declare_or_get_parameter<>)
                params["desired_linear_vel"] = {"type": "double", "default": None, "deprecated": "max_linear_vel"}
            return {"file": f"{PACKAGE}/{name}", "commit": commit, "parameters": params}
    raise SystemExit(f"{branch}: no RPP parameter declarations found")


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    repo = Path(args[0])
    doc = {
        "source": "https://github.com/ros-navigation/navigation2",
        "extracted_by": "tools/nav2_rpp_parameters.py",
        "plugin": "nav2_regulated_pure_pursuit_controller::RegulatedPurePursuitController",
        "distros": {distro: parameters(repo, branch) for distro, branch in BRANCHES.items()},
    }
    OUT.write_text(json.dumps(doc, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    for distro, d in doc["distros"].items():
        print(f"{distro}: {len(d['parameters'])} parameters from {d['file']} at {d['commit'][:10]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
