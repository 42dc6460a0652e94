# An L-shaped field (a concave boundary) with a keep-out against its lower edge: the contour
# runs around the keep-out as part of the boundary, and lanes stop at it on both sides.
# ssmr mission coverage config/fields/concave_field.yaml --swath 0.3 --out sweep.yaml
name: concave_field
description: L-shaped, 4 m x 3 m overall, a 0.6 m x 0.6 m keep-out on its lower edge
boundary: [[0.0, 0.0], [4.0, 0.0], [4.0, 1.5], [2.0, 1.5], [2.0, 3.0], [0.0, 3.0]]
keep_out:
  - [[2.4, 0.0], [3.0, 0.0], [3.0, 0.6], [2.4, 0.6]]
start: {x: 0.15, y: 0.15, theta: 0.0}
