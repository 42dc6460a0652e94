# Paper Table 2, point stabilisation case 5: from (-1, -2, 3.14159) to the origin.
name: table2_case5
tolerance: 0.001
goal_tolerance: 0.001
start: {x: -1.0, y: -2.0, theta: 3.141592653589793}
waypoints:
  - {x: 0.0, y: 0.0, theta: 0.0}
