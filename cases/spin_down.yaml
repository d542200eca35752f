# Spin-down of rigid rotation in a circular container whose wall stops at t = 0 (paper 4.1, example 2;
# docs/validation.md). The fluid starts in rigid rotation u = Omega r with its centrifugal pressure; the wall
# is at rest, and the flow decays as the Bessel series of csph.analysis.references.spin_down_velocity, the
# slowest mode at j_11^2 nu / R^2 = 14.68 nu / R^2 (0.68 s here).
#
# Ring-arranged particles (the default here, paper Fig. 8a) against the square lattice (Fig. 8b):
#   csph run cases/spin_down.yaml --set fluid_blocks.0.lattice=cartesian
# Re = Omega R^2 / nu = 10; 20 fluid rings and 3 wall rings, as the paper's 23 rings.
name: spin_down
description: Spin-down in a circular container, ring-arranged particles, against the Bessel series
dimension: 2
particles:
  spacing: 0.05            # R / 20: 20 fluid rings
  smoothing_ratio: 1.3
fluid:
  model: newtonian
  density: 1000.0
  kinematic_viscosity: 0.1
equation_of_state:
  form: linear
  sound_speed: 20.0        # 20 x Omega R: density errors about 0.25 %
scheme:
  gradient: tsph
  # no shocks at Re = 10: the default artificial viscosity (0.1) adds about 8 % to the viscosity in this
  # shear flow and the angular momentum falls 6.6 % below the series by t = 0.8 s
  artificial_viscosity: {coefficient: 0.0}
time:
  end: 0.8                 # the paper's Fig. 8 time
walls:
  - type: cylinder
    centre: [0.0, 0.0]
    radius: 1.0
    fluid: inside
fluid_blocks:
  - type: cylinder
    min: [-1.0, -1.0]
    max: [1.0, 1.0]
    lattice: rings
    velocity: {type: rotation, angular_velocity: 1.0, centre: [0.0, 0.0]}
output:
  every: 0.1
