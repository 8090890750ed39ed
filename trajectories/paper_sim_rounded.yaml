# The paper_sim rectangle (Luan & Thinh 2020, Fig. 18) timed by toppra without stopping at the corners: each corner
# is rounded by a blend that stays within 0.25 m of it (the waypoints' `tolerance`), the straight edges are kept,
# and the platform keeps moving all the way round. Without a tolerance the path would have to stop at every corner
# (no coordinate may keep moving there without overshooting the rectangle).
name: paper-sim-rounded
description: the paper_sim rectangle with corners rounded within 0.25 m, time-optimal without stops (toppra)
generator: toppra
rate: 100
stop_at_waypoints: false
start: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
limits:
  velocity: [1.0, 1.0, 1.0, 0.3, 0.3, 0.3]
  acceleration: [0.5, 0.5, 0.5, 0.2, 0.2, 0.2]
waypoints:
  - {pose: [5.0, 0.0, 1.5, 0.0, 0.0, 0.0], tolerance: {position: 0.25}}
  - {pose: [5.0, 3.5, 1.5, 0.0, 0.0, 0.0], tolerance: {position: 0.25}}
  - {pose: [-5.0, 3.5, 1.5, 0.0, 0.0, 0.0], tolerance: {position: 0.25}}
  - {pose: [-5.0, -3.5, 1.5, 0.0, 0.0, 0.0], tolerance: {position: 0.25}}
  - {pose: [5.0, -3.5, 1.5, 0.0, 0.0, 0.0], tolerance: {position: 0.25}}
  - {pose: [5.0, 0.0, 1.5, 0.0, 0.0, 0.0], tolerance: {position: 0.25}}
  - {pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]}
