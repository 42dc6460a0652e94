"""The only modules that import rclpy: the two nodes, message conversions, parameters, QoS,
spinning, the run monitor, the bag recorder and player.
"""
