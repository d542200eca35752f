# Monaghan's (1994) elliptical drop, 2D (docs/validation.md): a free inviscid disc of radius 1 m with the
# linear velocity u = -A0 x, v = A0 y, A0 = 100 1/s, stretches into an ellipse whose semi-major axis is
# 1.9445 m at t = 0.0076 s (the ODE in csph.analysis.references.ellipsoid_drop). The start carries the
# pressure that keeps the field exact (drop_pressure), zero on the surface.
name: drop_2d
dimension: 2
particles: {spacing: 0.025, smoothing_ratio: 1.3}
fluid: {density: 1000.0, kinematic_viscosity: 1.0e-6}
# U = A0 R = 100 m/s: c = 1400 m/s keeps Mach near 0.07
equation_of_state: {form: linear, sound_speed: 1400.0}
scheme:
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  artificial_viscosity: {coefficient: 0.0}
time: {end: 0.0076}
domain: {min: [-2.5, -2.5], max: [2.5, 2.5]}
fluid_blocks:
  - type: ellipsoid
    min: [-1.0, -1.0]
    max: [1.0, 1.0]
    velocity: {type: linear, gradient: [[-100.0, 0.0], [0.0, 100.0]], origin: [0.0, 0.0]}
    drop_pressure: true
output: {every: 0.00076}
reference: {velocity: 100.0, length: 2.0}
