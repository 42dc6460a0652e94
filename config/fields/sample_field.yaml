# A 6 m x 4 m field with one keep-out (a marked obstacle), in the odometry frame.
# ssmr mission coverage config/fields/sample_field.yaml --swath 0.3 --out sweep.yaml
name: sample_field
description: 6 m x 4 m with one 0.8 m x 0.8 m keep-out; the robot starts in a corner
boundary: [[0.0, 0.0], [6.0, 0.0], [6.0, 4.0], [0.0, 4.0]]
keep_out:
  - [[3.4, 1.5], [4.2, 1.5], [4.2, 2.3], [3.4, 2.3]]
start: {x: 0.15, y: 0.15, theta: 0.0}
