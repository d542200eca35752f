# Collapse of a water column a x 2a (Martin & Moyce 1952, a = 2.25 in; docs/validation.md).
# Compare the surge front Z = x/a with T = t sqrt(2 g / a): csph plot or tests/test_validation.py.
name: dam_break
dimension: 2
particles: {spacing: 1.42875e-3, smoothing_ratio: 1.3}
fluid: {density: 1000.0, kinematic_viscosity: 1.0e-6}
equation_of_state: {form: tait, sound_speed: 20.0}
scheme:
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  artificial_viscosity: {coefficient: 0.1, alpha: 0.2}
# The acoustic limit sets this case's step, so the one-evaluation integrator halves its cost with the same
# front (docs/method.md): --set time.integrator=extrapolated_midpoint
# Run on past the impact on the far wall (t = 0.24 s) with mirror walls, take Fickian shifting with them,
# which keeps the fluid at the wall from clumping in tension (docs/walls.md): --set
# wall_particles.treatment=mirror --set scheme.particle_shifting.form=fickian
time: {end: 0.2, integrator: predictor_corrector}
body_force: [0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0], max: [0.3429, 0.1715], open: [+y]}
wall_particles: {layers: auto, spacing_across: 1.0, hydrostatic_correction: true}
fluid_blocks:
  - {min: [0.0, 0.0], max: [0.05715, 0.1143], hydrostatic: true}
output: {every: 0.01, diagnostics_every: 0.005}
