# Luan & Thinh 2020, the experimental prototype (Table 1, Section 7.2): frame 3 x 6 x 3 m, 50 kg platform,
# 8 cables from the top in a CoGiRo-like crossed layout (of the two cables of a corner, one goes to a top and one
# to a bottom corner of the platform), 8 winches driven by 4 Siemens S7-1200 (2 axes each).
# The PLC addresses point at the emulated rig on this machine; change host/port for a real rig.
name: paper-prototype
description: Luan & Thinh 2020 prototype, 8 cables from the top, 4 S7-1200 PLCs
gravity: 9.81
frame: {min: [-1.5, -3.0, 0.0], max: [1.5, 3.0, 3.0]}
platform:
  mass: 50.0
  size: [0.3, 0.3, 0.5]
  com: [0.0, 0.0, 0.0]
cable:
  linear_density: 0.09     # kg/m
  youngs_modulus: 3.5e9    # Pa
  area: 4.0e-6             # m^2 (EA = 14 kN)
  tension_min: 10.0        # N
  tension_max: 1500.0      # N
cables:
  - name: c1
    anchor: [1.4, 3, 3]
    attachment: [0.15, -0.15, -0.25]
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc1, axis: 0, max_speed: 1.0, max_acceleration: 5.0}
  - name: c2
    anchor: [1.5, 2.9, 3]
    attachment: [-0.15, 0.15, 0.25]
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc1, axis: 1, max_speed: 1.0, max_acceleration: 5.0}
  - name: c3
    anchor: [-1.4, 3, 3]
    attachment: [-0.15, -0.15, -0.25]
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc2, axis: 0, max_speed: 1.0, max_acceleration: 5.0}
  - name: c4
    anchor: [-1.5, 2.9, 3]
    attachment: [0.15, 0.15, 0.25]
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc2, axis: 1, max_speed: 1.0, max_acceleration: 5.0}
  - name: c5
    anchor: [-1.4, -3, 3]
    attachment: [-0.15, 0.15, -0.25]
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc3, axis: 0, max_speed: 1.0, max_acceleration: 5.0}
  - name: c6
    anchor: [-1.5, -2.9, 3]
    attachment: [0.15, -0.15, 0.25]
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc3, axis: 1, max_speed: 1.0, max_acceleration: 5.0}
  - name: c7
    anchor: [1.4, -3, 3]
    attachment: [0.15, 0.15, -0.25]
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc4, axis: 0, max_speed: 1.0, max_acceleration: 5.0}
  - name: c8
    anchor: [1.5, -2.9, 3]
    attachment: [-0.15, -0.15, 0.25]
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc4, axis: 1, max_speed: 1.0, max_acceleration: 5.0}
plcs:
  - {name: plc1, host: 127.0.0.1, port: 10201, rack: 0, slot: 1, db: 10}
  - {name: plc2, host: 127.0.0.1, port: 10202, rack: 0, slot: 1, db: 10}
  - {name: plc3, host: 127.0.0.1, port: 10203, rack: 0, slot: 1, db: 10}
  - {name: plc4, host: 127.0.0.1, port: 10204, rack: 0, slot: 1, db: 10}
