# Paper Table 2, point stabilisation case 4: from (2, 1, 0) to the origin.
name: table2_case4
tolerance: 0.001
goal_tolerance: 0.001
start: {x: 2.0, y: 1.0, theta: 0}
waypoints:
  - {x: 0.0, y: 0.0, theta: 0.0}
