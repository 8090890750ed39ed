# The paper_sim rectangle (Luan & Thinh 2020, Fig. 18) timed by toppra: the fastest motion within the velocity and
# acceleration limits whose tension distribution stays feasible (inertia included), stopping at each corner.
name: paper-sim-toppra
description: the paper_sim rectangle, time-optimal under velocity, acceleration and the cables' tension limits (toppra)
generator: toppra
rate: 100
start: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
limits:
  velocity: [1.0, 1.0, 1.0, 0.3, 0.3, 0.3]
  acceleration: [0.5, 0.5, 0.5, 0.2, 0.2, 0.2]
  jerk: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
waypoints:
  - {pose: [5.0, 0.0, 1.5, 0.0, 0.0, 0.0]}
  - {pose: [5.0, 3.5, 1.5, 0.0, 0.0, 0.0]}
  - {pose: [-5.0, 3.5, 1.5, 0.0, 0.0, 0.0]}
  - {pose: [-5.0, -3.5, 1.5, 0.0, 0.0, 0.0]}
  - {pose: [5.0, -3.5, 1.5, 0.0, 0.0, 0.0]}
  - {pose: [5.0, 0.0, 1.5, 0.0, 0.0, 0.0]}
  - {pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]}
