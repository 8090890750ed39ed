# Luan & Thinh 2020, Section 7.1 (Fig. 18-19): a closed path in the plane z = 1.5 m with zero orientation,
# rest-to-rest 5th-order segments, spanning most of the 15 x 11 m simulation workspace.
name: paper-sim
description: closed rectangle at z = 1.5 m through the simulation workspace, quintic segments
generator: quintic
rate: 100
start: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
limits:
  velocity: [1.0, 1.0, 1.0, 0.3, 0.3, 0.3]
  acceleration: [0.5, 0.5, 0.5, 0.2, 0.2, 0.2]
  jerk: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
waypoints:
  - {pose: [5.0, 0.0, 1.5, 0.0, 0.0, 0.0], duration: 12.0}
  - {pose: [5.0, 3.5, 1.5, 0.0, 0.0, 0.0], duration: 9.0}
  - {pose: [-5.0, 3.5, 1.5, 0.0, 0.0, 0.0], duration: 20.0}
  - {pose: [-5.0, -3.5, 1.5, 0.0, 0.0, 0.0], duration: 15.0}
  - {pose: [5.0, -3.5, 1.5, 0.0, 0.0, 0.0], duration: 20.0}
  - {pose: [5.0, 0.0, 1.5, 0.0, 0.0, 0.0], duration: 9.0}
  - {pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0], duration: 12.0}
