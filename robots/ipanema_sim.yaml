# Luan & Thinh 2020, simulation configuration 2 (Table 1): an IPAnema-1-like fully constrained robot.
# 4 cables from the top corners of the frame to the top corners of the platform, 4 from the bottom corners
# of the frame to the bottom corners of the platform (docs/robots.md).
name: ipanema-sim
description: IPAnema-1-like CDPR, 4 cables from the top and 4 from the bottom (Luan & Thinh 2020, configuration 2)
gravity: 9.81
frame: {min: [-7.5, -5.5, 0.0], max: [7.5, 5.5, 6.0]}
platform:
  mass: 50.0
  size: [0.3, 0.3, 0.5]
  com: [0.0, 0.0, 0.0]
cable:
  linear_density: 0.067
  youngs_modulus: 2.0e9
  area: 2.0e-6
  tension_min: 10.0
  tension_max: 1000.0
  # The paper's E = 2 GPa on 2 mm^2 (EA = 4 kN) strains the cables up to 15 % along paper_sim: past the 10 %
  # linear-elastic limit assumed by default (docs/verdicts.md). The simulation keeps the paper's parameters, so it
  # states its own limit: the strain at tension_max (1000 N / 4 kN).
  max_strain: 0.25
cables:
  - name: c1
    anchor: [7.5, 5.5, 6]
    attachment: [0.15, 0.15, 0.25]
  - name: c2
    anchor: [7.5, 5.5, 0]
    attachment: [0.15, 0.15, -0.25]
  - name: c3
    anchor: [-7.5, 5.5, 6]
    attachment: [-0.15, 0.15, 0.25]
  - name: c4
    anchor: [-7.5, 5.5, 0]
    attachment: [-0.15, 0.15, -0.25]
  - name: c5
    anchor: [-7.5, -5.5, 6]
    attachment: [-0.15, -0.15, 0.25]
  - name: c6
    anchor: [-7.5, -5.5, 0]
    attachment: [-0.15, -0.15, -0.25]
  - name: c7
    anchor: [7.5, -5.5, 6]
    attachment: [0.15, -0.15, 0.25]
  - name: c8
    anchor: [7.5, -5.5, 0]
    attachment: [0.15, -0.15, -0.25]
