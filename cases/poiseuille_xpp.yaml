# Start-up channel flow of a shear-thinning XPP fluid with the corrected scheme (CSPH).
# Periodic along x, plates at y = 0 and y = L, driven from rest by a body force F = 2e-2 m/s^2; the
# wall shear rate reaches Wi of about 1 and the centre velocity settles at about 1.35 times the
# Newtonian F L^2 / (8 nu0) = 2.5e-3 m/s. tests/test_validation.py compares it with a 1D
# finite-difference solve of the same model (0.94 % at 20 across).
# The linear EOS: the quadratic one cannot balance the XPP normal-stress gradients (docs/method.md).
name: poiseuille_xpp
dimension: 2
particles: {spacing: 5.0e-5, smoothing_ratio: 1.5}
fluid:
  model: xpp
  density: 1000.0
  kinematic_viscosity: 1.0e-6
  solvent_ratio: 0.3
  modes:
    - {relaxation_time: 0.1, share: 1.0, stretch_ratio: 0.3, arms: 2, anisotropy: 0.2}
equation_of_state: {form: linear, sound_speed: 0.04}
scheme:
  gradient: csph
  artificial_viscosity: {coefficient: 0.0}
time: {end: 1.0}
body_force: [2.0e-2, 0.0]
domain: {min: [0.0, 0.0], max: [6.0e-4, 1.0e-3], periodic: [true, false]}
walls:
  - {type: plane, point: [0.0, 0.0], normal: [0.0, 1.0]}
  - {type: plane, point: [0.0, 1.0e-3], normal: [0.0, -1.0]}
wall_particles: {layers: auto, spacing_across: 1.0}
fluid_blocks:
  - {min: [0.0, 0.0], max: [6.0e-4, 1.0e-3]}
output: {every: 0.05, diagnostics_every: 0.01}
reference: {velocity: 3.4e-3, length: 1.0e-3}
