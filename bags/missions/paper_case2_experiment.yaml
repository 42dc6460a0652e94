# Paper Table 4, case 2, as on the real robot: the same way-points as config/missions/paper_case2.yaml,
# but the last way-point counts as reached at Sigma < 0.01, the experimental Sigma_ss of the paper
# (0.0075-0.0098). Used by the sample bag paper_case2_noisy (see bags/README.md).
name: paper_case2_experiment
tolerance: 0.1
goal_tolerance: 0.01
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
