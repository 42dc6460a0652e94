"""Fake robot + controller on a ROS 2 install: ``ros2 launch ssmr_control sim.launch.py``.

Arguments (``name:=value``):

- ``mission_file``: mission YAML (default: the installed ``config/missions/paper_case2.yaml``);
- ``law``: posture law (default ``robust``);
- ``params_file``: parameters of both nodes (default: the installed ``config/ssmr_params.yaml``);
- ``use_stamped_cmd_vel``: TwistStamped (``true``, default) or Twist on ``cmd_vel``, both nodes;
- ``x_icr_plant``: the fake robot's ICR offset [m], to study mismatch (default 0.045);
- ``start_x``, ``start_y``, ``start_theta``: the fake robot's initial pose (default 0, 0, 0.5,
  the start of paper case 2);
- ``quantize``: emulate the OpenCR bridge's int32(x*100) dead band (default ``false``);
- ``faults``: fault profiles for the fake robot, comma-separated (``drop30,noise``; default
  none; see ``docs/reliability.md``), ``fault_seed``: their seed (default 0).

The controller starts the mission on its own (``autostart``). Follow it with
``ros2 topic echo /controller/status`` or RViz (``/controller/path``, ``/controller/markers``).

The ``launch`` imports are inside :func:`generate_launch_description`, so this file can be
imported (and byte-compiled by the tests) where ``launch`` is not installed.
"""

from __future__ import annotations

import os


def generate_launch_description():  # noqa: D103  (the launch entry point)
    from ament_index_python.packages import get_package_share_directory
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.substitutions import LaunchConfiguration, PythonExpression
    from launch_ros.actions import Node
    from launch_ros.parameter_descriptions import ParameterValue

    share = get_package_share_directory("ssmr_control")
    defaults = {
        "mission_file": os.path.join(share, "config", "missions", "paper_case2.yaml"),
        "law": "robust",
        "params_file": os.path.join(share, "config", "ssmr_params.yaml"),
        "use_stamped_cmd_vel": "true",
        "x_icr_plant": "0.045",
        "start_x": "0.0",
        "start_y": "0.0",
        "start_theta": "0.5",
        "quantize": "false",
        "faults": "",
        "fault_seed": "0",
    }
    args = [DeclareLaunchArgument(k, default_value=v) for k, v in defaults.items()]
    cfg = {k: LaunchConfiguration(k) for k in defaults}
    stamped = ParameterValue(cfg["use_stamped_cmd_vel"], value_type=bool)
    start = PythonExpression(["[float(", cfg["start_x"], "), float(", cfg["start_y"], "), float(",
                              cfg["start_theta"], ")]"])
    fake_robot = Node(
        package="ssmr_control", executable="fake_robot", name="fake_robot", output="screen",
        parameters=[cfg["params_file"], {
            "use_stamped_cmd_vel": stamped,
            "x_icr": ParameterValue(cfg["x_icr_plant"], value_type=float),
            "initial_pose": ParameterValue(start, value_type=None),
            "quantize": ParameterValue(cfg["quantize"], value_type=bool),
            "faults": ParameterValue(cfg["faults"], value_type=str),
            "fault_seed": ParameterValue(cfg["fault_seed"], value_type=int),
        }],
    )
    controller = Node(
        package="ssmr_control", executable="controller", name="controller", output="screen",
        parameters=[cfg["params_file"], {
            "mission_file": cfg["mission_file"], "law": cfg["law"], "autostart": True,
            "use_stamped_cmd_vel": stamped,
        }],
    )
    return LaunchDescription([*args, fake_robot, controller])
