# The paper's prototype (robots/paper_prototype.yaml: Luan & Thinh 2020, Table 1, Section 7.2) with the swivel
# pulleys every real winch has: each cable comes up from its winch below along the vertical line through its
# anchor, wraps over a 40 mm wheel (radius to the cable's centreline) that swivels about that line, and leaves it
# toward the platform (docs/cable-models.md, "Swivel pulley"). `anchor` is where the cable first touches the wheel.
# Planning this robot as if its anchors were fixed points costs millimetres (README, "Pulleys").
name: paper-prototype-pulleys
description: Luan & Thinh 2020 prototype with 40 mm swivel pulleys (inlet below), 8 cables, 4 S7-1200 PLCs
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
    pulley: {radius: 0.04, inlet: below}
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc1, axis: 0, max_speed: 1.0, max_acceleration: 5.0}
  - name: c2
    anchor: [1.5, 2.9, 3]
    attachment: [-0.15, 0.15, 0.25]
    pulley: {radius: 0.04, inlet: below}
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc1, axis: 1, max_speed: 1.0, max_acceleration: 5.0}
  - name: c3
    anchor: [-1.4, 3, 3]
    attachment: [-0.15, -0.15, -0.25]
    pulley: {radius: 0.04, inlet: below}
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc2, axis: 0, max_speed: 1.0, max_acceleration: 5.0}
  - name: c4
    anchor: [-1.5, 2.9, 3]
    attachment: [0.15, 0.15, 0.25]
    pulley: {radius: 0.04, inlet: below}
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc2, axis: 1, max_speed: 1.0, max_acceleration: 5.0}
  - name: c5
    anchor: [-1.4, -3, 3]
    attachment: [-0.15, 0.15, -0.25]
    pulley: {radius: 0.04, inlet: below}
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc3, axis: 0, max_speed: 1.0, max_acceleration: 5.0}
  - name: c6
    anchor: [-1.5, -2.9, 3]
    attachment: [0.15, -0.15, 0.25]
    pulley: {radius: 0.04, inlet: below}
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc3, axis: 1, max_speed: 1.0, max_acceleration: 5.0}
  - name: c7
    anchor: [1.4, -3, 3]
    attachment: [0.15, 0.15, -0.25]
    pulley: {radius: 0.04, inlet: below}
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc4, axis: 0, max_speed: 1.0, max_acceleration: 5.0}
  - name: c8
    anchor: [1.5, -2.9, 3]
    attachment: [-0.15, -0.15, 0.25]
    pulley: {radius: 0.04, inlet: below}
    winch: {drum_radius: 0.05, counts_per_rev: 131072, gear_ratio: 10.0, plc: plc4, axis: 1, max_speed: 1.0, max_acceleration: 5.0}
plcs:
  - {name: plc1, host: 127.0.0.1, port: 10201, rack: 0, slot: 1, db: 10}
  - {name: plc2, host: 127.0.0.1, port: 10202, rack: 0, slot: 1, db: 10}
  - {name: plc3, host: 127.0.0.1, port: 10203, rack: 0, slot: 1, db: 10}
  - {name: plc4, host: 127.0.0.1, port: 10204, rack: 0, slot: 1, db: 10}
