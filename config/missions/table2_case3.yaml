# Paper Table 2, point stabilisation case 3: from (1, 0, 1.5708) to the origin.
name: table2_case3
tolerance: 0.001
goal_tolerance: 0.001
start: {x: 1.0, y: 0.0, theta: 1.5707963267948966}
waypoints:
  - {x: 0.0, y: 0.0, theta: 0.0}
