# Paper Table 4, case 2. Starts at (0, 0, 0.5), which is also way-point 1.
name: paper_case2
tolerance: 0.1            # epsilon: switch to the next way-point when Sigma < epsilon
goal_tolerance: 0.001     # stop at the last way-point when Sigma < goal_tolerance
start: {x: 0.0, y: 0.0, theta: 0.5}
waypoints:
  - {x: 0.0, y: 0.0, theta: 0.5}
  - {x: 1.0, y: 0.73, theta: 0.44}
  - {x: 1.5, y: 0.86, theta: 0.1}
  - {x: 2.0, y: 0.88, theta: 0.021}
  - {x: 2.5, y: 0.9, theta: 0.08}
  - {x: 3.0, y: 0.97, theta: 0.18}
  - {x: 3.5, y: 1.11, theta: 0.36}
  - {x: 4.0, y: 1.39, theta: 0.65}
  - {x: 4.5, y: 1.82, theta: 0.66}
  - {x: 5.0, y: 1.75, theta: -1.06}
