"""The launch files' actions that are more than a node: the controller's bounded respawn.

``launch`` is imported inside the callback: it is part of a ROS install, not of the PyPI
wheels, and the launch files are tested with it stubbed.
"""

from __future__ import annotations

from typing import Any, Callable

from ssmr_control.control.launch_args import RESPAWN_DELAY, Respawn

__all__ = ["restarting"]


def restarting(make_node: Callable[[], Any], policy: Respawn) -> Callable[[Any, Any], list[Any]]:
    """The controller's ``on_exit`` (launch's ExecuteProcess ``on_exit``: called with the
    ProcessExited event and the launch context): restart it through ``make_node`` after
    :data:`~ssmr_control.control.launch_args.RESPAWN_DELAY` while ``policy`` allows, else log
    and stop the launch.
    """
    def on_exit(event: Any, context: Any) -> list[Any]:
        from launch.actions import LogInfo, Shutdown, TimerAction  # type: ignore[import-not-found]

        restart, stop, message = policy.after_exit(event.returncode, context.is_shutdown)
        actions: list[Any] = [LogInfo(msg=message)] if message else []
        if restart:
            actions.append(TimerAction(period=RESPAWN_DELAY, actions=[make_node()]))
        elif stop:
            actions.append(Shutdown(reason=message))
        return actions

    return on_exit
