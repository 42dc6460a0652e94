"""Fake robot + controller on a ROS 2 install: ``ros2 launch ssmr_control sim.launch.py``.

Arguments (``name:=value``; ``ros2 launch ssmr_control sim.launch.py --show-args`` lists them):
``mission_file``, ``law``, ``params_file``, ``use_stamped_cmd_vel``, ``x_icr_plant`` (the fake
robot's x_ICR [m], to study mismatch), ``odom_point`` (the point the fake robot's odometry
reports), ``start_x``, ``start_y``, ``start_theta`` (the fake robot's start [m, m, rad]),
``quantize``, ``faults`` (comma-separated profiles, ``none``; see ``docs/reliability.md``) and
``fault_seed``.

Which value a node gets: a launch argument the user gave > the ``params_file`` > (the fake
robot's start only) the mission's ``start:``, else the origin > the node default. Every
argument defaults to ``''``, "not given", so an unset argument never overrides the params
file. The mission is ``mission_file``, else the params file's, else the installed
``config/missions/paper_case2.yaml``. The mapping is
:func:`ssmr_control.control.launch_args.launch_plan`; it is tested without ``launch``.

The controller starts the mission on its own (``autostart``, unless the params file turns it
off). If it dies (a crash, a signal), the launch starts it again with the same parameters, at
most ``RESPAWN_MAX`` (3) times, one second later, and it resumes the mission at the way-point it
had reached; then it stops the launch with a message. A parameter error (exit status 2) is
never retried: the launch stops with a message. A clean exit (status 0: the controller alone
was stopped) is not restarted. The rule is :class:`ssmr_control.control.launch_args.Respawn`.
The progress file (``state_file``) is one per launch, in a temporary directory, so a new ``ros2
launch`` (whose fake robot starts over at the mission's start) starts the mission fresh. A
``state_file`` in ``params_file`` wins.
Follow it with ``ros2 topic echo /controller/status`` or RViz (``/controller/path``,
``/controller/markers``).

The ``launch`` imports are inside the functions, so this file can be imported (and
byte-compiled by the tests) where ``launch`` is not installed.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile


def _nodes(context):  # noqa: ANN001, ANN202  (an OpaqueFunction: resolved arguments -> nodes)
    from ament_index_python.packages import get_package_share_directory
    from launch.actions import LogInfo
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from ssmr_control.control.launch_args import (
        LAUNCH_ARGUMENTS,
        NODES,
        Respawn,
        given_arguments,
        launch_plan,
        read_params_file,
        write_overrides,
    )
    from ssmr_control.ros.launch_actions import restarting

    share = get_package_share_directory("ssmr_control")
    given = given_arguments({a.name: LaunchConfiguration(a.name).perform(context)
                             for a in LAUNCH_ARGUMENTS})
    params_file = given.get("params_file")
    parsed = read_params_file(params_file) if params_file else None
    plan = launch_plan(
        given, parsed,
        default_mission=os.path.join(share, "config", "missions", "paper_case2.yaml"),
        namespace=context.launch_configurations.get("ros_namespace") or "/",
    )
    actions = [LogInfo(msg="ssmr_control sim.launch.py: " + plan.summary())]
    state_dir = tempfile.mkdtemp(prefix="ssmr_launch_state_")
    atexit.register(shutil.rmtree, state_dir, True)
    for node in NODES:
        parameters: list = [params_file] if params_file else []
        text = plan.override_yaml(node)
        if text:
            # after the params file: it wins
            parameters.append(write_overrides(f"ssmr_launch_{node}_", text))
        if node != "controller":
            actions.append(Node(package="ssmr_control", executable=node, name=node,
                                output="screen", parameters=parameters))
            continue
        # first, so that a state_file in the params file wins
        parameters.insert(0, {"state_file": os.path.join(state_dir, "controller.progress.json")})

        def make_controller(parameters=parameters):  # noqa: ANN001, ANN202
            # A fresh action per start (an action runs once). launch's own respawn (with
            # respawn_max_retries in Jazzy) restarts whatever the exit status; this one also
            # leaves a parameter error (exit status 2) and a clean end alone.
            return Node(package="ssmr_control", executable="controller", name="controller",
                        output="screen", parameters=parameters,
                        on_exit=restarting(make_controller, policy))

        policy = Respawn()
        actions.append(make_controller())
    return actions


def generate_launch_description():  # noqa: D103  (the launch entry point)
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    from launch import LaunchDescription
    from ssmr_control.control.launch_args import LAUNCH_ARGUMENTS, NOT_GIVEN

    args = [DeclareLaunchArgument(a.name, default_value=NOT_GIVEN, description=a.description)
            for a in LAUNCH_ARGUMENTS]
    return LaunchDescription([*args, OpaqueFunction(function=_nodes)])
