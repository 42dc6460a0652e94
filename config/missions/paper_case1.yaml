# Paper Table 4, case 1: a circle of radius 1 around (2, 0). The paper gives no start pose; we start at the origin facing +X (our assumption).
name: paper_case1
tolerance: 0.1            # epsilon: switch to the next way-point when Sigma < epsilon
goal_tolerance: 0.001     # stop at the last way-point when Sigma < goal_tolerance
start: {x: 0.0, y: 0.0, theta: 0.0}
waypoints:
  - {x: 0.5, y: -1.0, theta: 0.5}
  - {x: 1.0, y: 0.0, theta: 1.57}
  - {x: 1.29, y: 0.71, theta: 0.78}
  - {x: 2.0, y: 1.0, theta: 0.0}
  - {x: 2.71, y: 0.71, theta: -0.78}
  - {x: 3.0, y: 0.0, theta: -1.57}
  - {x: 2.71, y: -0.71, theta: -2.35}
  - {x: 2.0, y: -1.0, theta: -3.14}
  - {x: 1.29, y: -0.71, theta: 2.35}
  - {x: 1.0, y: 0.0, theta: 1.57}
