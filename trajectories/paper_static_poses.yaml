# Luan & Thinh 2020, Section 7.2 and Table 2: the prototype moves point to point from home (0, 0, 1.5)
# through the ten test positions P1..P10 and back home, slowly, stopping at each point for the measurement.
name: paper-static-poses
description: Table 2 static-pose test on the prototype, point to point, 5 s stop at each point
generator: quintic
rate: 100
start: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
limits:
  velocity: [0.2, 0.2, 0.2, 0.1, 0.1, 0.1]
  acceleration: [0.2, 0.2, 0.2, 0.1, 0.1, 0.1]
  jerk: [1.0, 1.0, 1.0, 0.5, 0.5, 0.5]
waypoints:
  - {pose: [0.22, -0.45, 1.43, 0.0, 0.0, 0.0], dwell: 5.0}    # P1
  - {pose: [-0.13, 1.42, 0.68, 0.0, 0.0, 0.0], dwell: 5.0}    # P2
  - {pose: [-0.29, -0.25, 1.52, 0.0, 0.0, 0.0], dwell: 5.0}   # P3
  - {pose: [0.30, 1.26, 2.31, 0.0, 0.0, 0.0], dwell: 5.0}     # P4
  - {pose: [-0.47, 0.80, 2.17, 0.0, 0.0, 0.0], dwell: 5.0}    # P5
  - {pose: [0.48, -0.85, 0.72, 0.0, 0.0, 0.0], dwell: 5.0}    # P6
  - {pose: [-1.08, -0.75, 2.54, 0.0, 0.0, 0.0], dwell: 5.0}   # P7
  - {pose: [0.26, 1.06, 0.44, 0.0, 0.0, 0.0], dwell: 5.0}     # P8
  - {pose: [0.45, -1.73, 1.71, 0.0, 0.0, 0.0], dwell: 5.0}    # P9
  - {pose: [0.67, 0.52, 2.02, 0.0, 0.0, 0.0], dwell: 5.0}     # P10
  - {pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]}                    # home
