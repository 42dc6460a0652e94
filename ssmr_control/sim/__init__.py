"""DDS-free simulation above the core: the plants (kinematic, MuJoCo), fault stages, the
nodes' closed loop without DDS, and the reproduction's simulation runs. No rclpy.
"""
