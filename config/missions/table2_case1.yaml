# Paper Table 2, point stabilisation case 1: from (3, 2, 1) to the origin.
name: table2_case1
tolerance: 0.001
goal_tolerance: 0.001
start: {x: 3.0, y: 2.0, theta: 1}
waypoints:
  - {x: 0.0, y: 0.0, theta: 0.0}
