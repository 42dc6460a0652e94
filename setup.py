"""ament_python package setup for ssmr_control.

The ROS client libraries (rclpy and the message packages) are *not* listed in
install_requires: on a ROS install they come from the distribution (package.xml). The
Makefile installs the PyPI wheels from requirements.txt for a plain virtual environment.
"""

from glob import glob

from setuptools import find_packages, setup

package_name = "ssmr_control"

setup(
    name=package_name,
    version="0.1.0",
    # The runtime only: the lab (lab/, package ssmr_lab) is a distribution of its own.
    packages=find_packages(include=[package_name, package_name + ".*"]),
    package_data={package_name: ["py.typed", "models/*.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/missions", glob("config/missions/*.yaml")),
        ("share/" + package_name + "/config/fields", glob("config/fields/*.yaml")),
        ("share/" + package_name + "/rviz", glob("rviz/*.rviz")),
    ],
    install_requires=["setuptools", "numpy", "pyyaml", "matplotlib", "tqdm", "rosbags", "mcap",
                      "shapely"],
    zip_safe=True,
    maintainer="ssmr_control developers",
    maintainer_email="ssmr-control@example.org",
    description=("Path following for skid-steering mobile robots (Ibrahim et al.): the paper's "
                 "law, a robust law, baselines and MPPI; a MuJoCo robot; slip calibration."),
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "ssmr = ssmr_control.cli.main:main",
            "controller = ssmr_control.ros.controller:main",
            "fake_robot = ssmr_control.ros.fake_robot:main",
        ],
    },
)
