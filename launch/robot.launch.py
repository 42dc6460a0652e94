"""The controller alone, on the remote PC, against ``turtlebot3_node``:
``ros2 launch ssmr_control robot.launch.py``.

Arguments (``name:=value``; ``--show-args`` lists them): ``params_file`` (the controller's
parameters, e.g. the ``robot.yaml`` of ``ssmr identify``), ``mission_file``, ``law``,
``use_stamped_cmd_vel`` (match ``turtlebot3_node``'s ``enable_stamped_cmd_vel``) and
``namespace`` (the robot's: the controller then uses ``<namespace>/odom``, ``imu``,
``cmd_vel``). No fake robot is started.

Which value the controller gets: a launch argument the user gave > the ``params_file`` > the
node default. Every argument defaults to ``''``, "not given". There is no default mission:
without ``mission_file`` (here or in the params file) the controller starts idle and waits for
a goal (RViz's 2D Goal Pose, ``rviz/ssmr_control.rviz``) or a plan on ``~/waypoints``. The
mapping is :func:`ssmr_control.control.launch_args.robot_launch_plan`; it is tested without
``launch``.

If the controller dies (a crash, a signal) the launch starts it again, at most ``RESPAWN_MAX``
(3) times, as ``sim.launch.py`` does (:class:`ssmr_control.control.launch_args.Respawn`), and it
resumes at the way-point it had reached from its state file (the default one under
``~/.ros``: the robot was not reset). A parameter error (exit status 2) and a clean exit are
never restarted. See ``docs/real-robot.md``.

The ``launch`` imports are inside the functions, so this file can be imported (and
byte-compiled by the tests) where ``launch`` is not installed.
"""

from __future__ import annotations


def _nodes(context):  # noqa: ANN001, ANN202  (an OpaqueFunction: resolved arguments -> nodes)
    from launch.actions import LogInfo
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from ssmr_control.control.launch_args import (
        ROBOT_LAUNCH_ARGUMENTS,
        Respawn,
        given_arguments,
        read_params_file,
        robot_launch_plan,
        write_overrides,
    )
    from ssmr_control.ros.launch_actions import restarting

    given = given_arguments({a.name: LaunchConfiguration(a.name).perform(context)
                             for a in ROBOT_LAUNCH_ARGUMENTS}, ROBOT_LAUNCH_ARGUMENTS)
    params_file = given.get("params_file")
    plan = robot_launch_plan(given, read_params_file(params_file) if params_file else None)
    parameters: list = [params_file] if params_file else []
    text = plan.override_yaml()
    if text:
        # after the params file: it wins
        parameters.append(write_overrides("ssmr_robot_launch_controller_", text))
    policy = Respawn(launch_file="robot.launch.py")

    def make_controller():  # noqa: ANN202  (a fresh action per start: an action runs once)
        return Node(package="ssmr_control", executable="controller", name="controller",
                    namespace=plan.namespace, output="screen", parameters=parameters,
                    on_exit=restarting(make_controller, policy))

    return [LogInfo(msg="ssmr_control robot.launch.py: " + plan.summary()), make_controller()]


def generate_launch_description():  # noqa: D103  (the launch entry point)
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    from launch import LaunchDescription
    from ssmr_control.control.launch_args import NOT_GIVEN, ROBOT_LAUNCH_ARGUMENTS

    args = [DeclareLaunchArgument(a.name, default_value=NOT_GIVEN, description=a.description)
            for a in ROBOT_LAUNCH_ARGUMENTS]
    return LaunchDescription([*args, OpaqueFunction(function=_nodes)])
