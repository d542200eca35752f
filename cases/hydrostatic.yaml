# Hydrostatic tank (docs/validation.md): a water column at rest must stay at rest, with the weakly
# compressible column's pressure rho0 c^2 (exp(g (H - z) / c^2) - 1), which exceeds rho0 g (H - z) by
# the fraction g (H - z) / (2 c^2). 2D, 1 m wide, 0.5 m deep.
name: hydrostatic
description: Water at rest in an open tank; pressure follows the hydrostatic column's.
dimension: 2
particles: {spacing: 0.02, smoothing_ratio: 1.5}
fluid: {density: 1000.0, kinematic_viscosity: 1.0e-2}
equation_of_state: {form: linear, sound_speed: 20.0}
scheme:
  # delta-SPH: the Molteni-Colagrossi term drifts under hydrostatic load (docs/method.md)
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  artificial_viscosity: {coefficient: 0.1, alpha: 1.0}
time: {end: 10.0}
body_force: [0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0], max: [1.0, 0.8], open: [+y]}
wall_particles: {layers: auto, spacing_across: 1.0, hydrostatic_correction: true}
fluid_blocks:
  - {min: [0.0, 0.0], max: [1.0, 0.5], hydrostatic: true}
output: {every: 1.0, diagnostics_every: 0.1}
