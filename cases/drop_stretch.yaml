# The paper's 3D stretching drop (section 4.2, example 1): a sphere of radius 0.5 m (the paper's 113,081
# particles at d0 = 0.0167 m fill this radius) with the divergence-free u = -100 x, v = -100 y, w = 200 z
# (the field the paper prints, u = -100 x, v = 100 y, w = -100 z, is not divergence-free). Its semi-axes
# follow the ellipsoid ODE (csph.analysis.references.ellipsoid_drop): 0.301, 0.301, 1.379 m at t = 0.0076 s.
# With scheme.gradient: csph, turn on particle shifting ({form: fickian}): without it the 3D CSPH
# drop becomes unstable near t = 0.005 s (docs/validation.md).
name: drop_stretch
dimension: 3
particles: {spacing: 0.0167, smoothing_ratio: 1.3}
fluid: {density: 1000.0, kinematic_viscosity: 1.0e-6}
# U = 200 * 0.5 = 100 m/s
equation_of_state: {form: linear, sound_speed: 1400.0}
scheme:
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  artificial_viscosity: {coefficient: 0.0}
time: {end: 0.0076}
domain: {min: [-0.8, -0.8, -2.0], max: [0.8, 0.8, 2.0]}
fluid_blocks:
  - type: ellipsoid
    min: [-0.5, -0.5, -0.5]
    max: [0.5, 0.5, 0.5]
    velocity: {type: linear, gradient: [[-100.0, 0.0, 0.0], [0.0, -100.0, 0.0], [0.0, 0.0, 200.0]], origin: [0.0, 0.0, 0.0]}
    drop_pressure: true
output: {every: 0.00076}
reference: {velocity: 100.0, length: 1.0}
