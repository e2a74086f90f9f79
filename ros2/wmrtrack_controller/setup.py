"""ament_python package of the ROS 2 node wmrtrack_controller: colcon build --packages-select wmrtrack_controller."""

from glob import glob

from setuptools import setup

PACKAGE = "wmrtrack_controller"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="WMRTrack",
    maintainer_email="wmrtrack@example.org",
    description="Runs WMRTrack's tuned gains on a differential-drive robot.",
    license="MIT",
    entry_points={"console_scripts": ["tracker = wmrtrack_controller.node:main"]},
)
