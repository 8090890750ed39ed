# Luan & Thinh 2020, simulation configuration 1 (Table 1): a CoGiRo-like suspended robot.
# All 8 cables leave from the top corners of the frame, two exit points per corner 0.3 m apart;
# the two cables of a corner go to two top corners of the platform and cross (docs/robots.md).
name: cogiro-sim
description: CoGiRo-like suspended CDPR, 8 cables from the top, crossed (Luan & Thinh 2020, configuration 1)
gravity: 9.81
frame: {min: [-7.5, -5.5, 0.0], max: [7.5, 5.5, 6.0]}
platform:
  mass: 50.0
  size: [0.3, 0.3, 0.5]
  com: [0.0, 0.0, 0.0]
cable:
  linear_density: 0.067    # kg/m
  youngs_modulus: 2.0e9    # Pa
  area: 2.0e-6             # m^2 (EA = 4 kN)
  tension_min: 10.0        # N
  tension_max: 1000.0      # N (25 % strain at EA = 4 kN)
cables:
  - name: c1
    anchor: [7.2, 5.5, 6]
    attachment: [0.15, -0.15, 0.25]
  - name: c2
    anchor: [7.5, 5.2, 6]
    attachment: [-0.15, 0.15, 0.25]
  - name: c3
    anchor: [-7.2, 5.5, 6]
    attachment: [-0.15, -0.15, 0.25]
  - name: c4
    anchor: [-7.5, 5.2, 6]
    attachment: [0.15, 0.15, 0.25]
  - name: c5
    anchor: [-7.2, -5.5, 6]
    attachment: [-0.15, 0.15, 0.25]
  - name: c6
    anchor: [-7.5, -5.2, 6]
    attachment: [0.15, -0.15, 0.25]
  - name: c7
    anchor: [7.2, -5.5, 6]
    attachment: [0.15, 0.15, 0.25]
  - name: c8
    anchor: [7.5, -5.2, 6]
    attachment: [-0.15, -0.15, 0.25]
