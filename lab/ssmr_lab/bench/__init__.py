"""Benchmarks of ``ssmr_control`` (``ssmr bench ...``): drivers, a reference echo node.

Nothing here is used by the nodes or the core; it only measures them. Each benchmark reports
ratios against a baseline measured in the same run (machines differ), and the absolute
figures beside them. The method of every figure is in ``docs/benchmarks.md``.

Modules:

- :mod:`.stats`: percentiles, machine description;
- :mod:`.echo`: the bare rclpy echo node (odom in, a fixed cmd_vel out);
- :mod:`.host`: runs the controller, the echo or the fake robot under a chosen executor;
- :mod:`.latency`: odom -> cmd_vel latency over DDS (``ssmr bench latency``);
- :mod:`.cpu`: CPU use of the controller and the fake robot at 20 Hz (``ssmr bench cpu``);
- :mod:`.simbench`: scalar vs batch simulator, region timing (``ssmr bench sim``, ``region``);
- :mod:`.lawbench`: microseconds per control step (``ssmr bench laws``);
- :mod:`.evalbench`: ``ssmr eval`` vs a raw rosbags read (``ssmr bench eval``);
- :mod:`.lockstep`: lock-step simulation time over DDS (``ssmr bench lockstep``);
- :mod:`.figures`: the latency CDF figure.
"""
