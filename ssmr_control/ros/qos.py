"""The QoS profiles of the package's topics, declared once.

The nodes publish and subscribe with the first group; the in-process observers of
``ssmr bringup``, ``ssmr soak`` and the benchmarks read with the second, which matches the
first and only has deeper queues.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

__all__ = ["SENSOR_QOS", "SENSOR_PUB_QOS", "CMD_QOS", "LATCHED_QOS", "PLAN_QOS", "CLOCK_QOS",
           "OBS_SENSOR_QOS", "OBS_CMD_QOS", "OBS_STATUS_QOS"]

_LAST, _RELIABLE = HistoryPolicy.KEEP_LAST, ReliabilityPolicy.RELIABLE

#: Odometry and IMU are sensor data: best effort, keep last. A best-effort subscription
#: matches both reliable (turtlebot3_node, fake_robot) and best-effort publishers.
SENSOR_QOS = qos_profile_sensor_data
#: The fake robot's sensors, like turtlebot3_node: reliable, keep last 10.
SENSOR_PUB_QOS = QoSProfile(history=_LAST, depth=10, reliability=_RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)
#: Commands must arrive: reliable, volatile (a stale command replayed later is dangerous).
CMD_QOS = QoSProfile(history=_LAST, depth=10, reliability=_RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
#: Status, mission and markers: latched, so a late subscriber (or a bag) gets the last value.
LATCHED_QOS = QoSProfile(history=_LAST, depth=1, reliability=_RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Plans from a planner (``~/waypoints``): reliable, a few deep.
PLAN_QOS = QoSProfile(history=_LAST, depth=5, reliability=_RELIABLE)
#: ``/clock``: reliable, keep last 10 (rclpy's time source subscribes best effort, which matches).
CLOCK_QOS = QoSProfile(history=_LAST, depth=10, reliability=_RELIABLE)

#: Observers observe, they do not control: deep reader queues, so that a busy machine (a
#: lock-step run at 30x real time) delays samples rather than overwriting them. Odometry is
#: read reliably (the fake robot's writer is reliable): a best-effort reader stalled on a
#: loaded machine lost consecutive samples next to a way-point, which inflated gamma.
OBS_SENSOR_QOS = QoSProfile(history=_LAST, depth=1000, reliability=_RELIABLE)
OBS_CMD_QOS = QoSProfile(history=_LAST, depth=1000, reliability=CMD_QOS.reliability)
OBS_STATUS_QOS = QoSProfile(history=_LAST, depth=100, reliability=_RELIABLE,
                            durability=LATCHED_QOS.durability)
