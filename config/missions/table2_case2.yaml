# Paper Table 2, point stabilisation case 2: from (-2.5, 1.5, -1) to the origin.
name: table2_case2
tolerance: 0.001
goal_tolerance: 0.001
start: {x: -2.5, y: 1.5, theta: -1}
waypoints:
  - {x: 0.0, y: 0.0, theta: 0.0}
