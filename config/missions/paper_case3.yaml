# Paper Table 4, case 3. Starts at (0, 0, 0.5), which is also way-point 1.
name: paper_case3
tolerance: 0.1            # epsilon: switch to the next way-point when Sigma < epsilon
goal_tolerance: 0.001     # stop at the last way-point when Sigma < goal_tolerance
start: {x: 0.0, y: 0.0, theta: 0.5}
waypoints:
  - {x: 0.0, y: 0.0, theta: 0.5}
  - {x: 1.0, y: 0.49, theta: 1.01}
  - {x: 1.5, y: 0.81, theta: 0.11}
  - {x: 2.0, y: 0.9, theta: 0.37}
  - {x: 2.5, y: 1.23, theta: 0.73}
  - {x: 3.0, y: 1.71, theta: 0.74}
  - {x: 3.5, y: 2.06, theta: 0.36}
  - {x: 4.0, y: 2.05, theta: -0.4}
  - {x: 4.5, y: 1.67, theta: -0.8}
  - {x: 5.0, y: 1.13, theta: -0.78}
  - {x: 5.5, y: 0.81, theta: -0.15}
  - {x: 6.0, y: 1.07, theta: 0.87}
  - {x: 6.5, y: 1.93, theta: 1.11}
  - {x: 7.0, y: 2.7, theta: 0.4}
