# A short hop on the prototype for a quick run on the (emulated) rig: home to Table 2's P1 and back, 2 s stop.
name: prototype-hop
description: home -> P1 -> home on the prototype, quintic, about 10 s
generator: quintic
rate: 100
start: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]
limits:
  velocity: [0.2, 0.2, 0.2, 0.1, 0.1, 0.1]
  acceleration: [0.2, 0.2, 0.2, 0.1, 0.1, 0.1]
waypoints:
  - {pose: [0.22, -0.45, 1.43, 0.0, 0.0, 0.0], dwell: 2.0}    # P1
  - {pose: [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]}                    # home
