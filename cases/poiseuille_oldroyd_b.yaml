# Start-up Poiseuille flow of an Oldroyd-B fluid between plates (Waters & King 1970; docs/validation.md).
# Periodic along x, plates at y = 0 and y = L, driven from rest by a body force F.
# Elasticity number E = lambda nu0 / L^2 = 0.1, beta0 = 0.3: the centre velocity overshoots its
# steady value u_max = F L^2 / (8 nu0) = 2.5e-5 m/s before it settles. 40 particles across.
name: poiseuille_oldroyd_b
dimension: 2
particles: {spacing: 2.5e-5, smoothing_ratio: 1.5}
fluid:
  model: oldroyd_b
  density: 1000.0
  kinematic_viscosity: 1.0e-6
  solvent_ratio: 0.3
  modes:
    - {relaxation_time: 0.1, share: 1.0}
equation_of_state: {form: quadratic, sound_speed: 1.25e-3}
scheme:
  artificial_viscosity: {coefficient: 0.0}
time: {end: 1.0}
body_force: [2.0e-4, 0.0]
domain: {min: [0.0, 0.0], max: [3.0e-4, 1.0e-3], periodic: [true, false]}
walls:
  - {type: plane, point: [0.0, 0.0], normal: [0.0, 1.0]}
  - {type: plane, point: [0.0, 1.0e-3], normal: [0.0, -1.0]}
wall_particles: {layers: auto, spacing_across: 1.0}
fluid_blocks:
  - {min: [0.0, 0.0], max: [3.0e-4, 1.0e-3]}
output: {every: 0.05, diagnostics_every: 0.01}
reference: {velocity: 2.5e-5, length: 1.0e-3}
