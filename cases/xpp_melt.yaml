# A two-mode XPP melt in a closed box, for `csph rheometry cases/xpp_melt.yaml` (and a short run).
# Parameters in the range of the paper's jet cases: rho0 = 1100 kg/m^3, nu0 = 0.01 m^2/s, beta0 = 0.3.
name: xpp_melt
description: Two-mode XPP melt; check its rheology before a long run.
dimension: 2
particles: {spacing: 0.005, smoothing_ratio: 1.3}
fluid:
  model: xpp
  density: 1100.0
  kinematic_viscosity: 0.01
  solvent_ratio: 0.3
  modes:
    - {relaxation_time: 0.01, share: 0.7, stretch_ratio: 0.8, arms: 2, anisotropy: 0.1}
    - {relaxation_time: 0.1, share: 0.3, stretch_ratio: 0.3, arms: 5, anisotropy: 0.1}
equation_of_state: {form: linear, sound_speed: 10.0}
scheme:
  density_diffusion: {form: delta_sph, coefficient: 0.1}
time: {end: 0.1}
body_force: [0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0], max: [0.2, 0.1], open: [+y]}
wall_particles: {layers: auto, spacing_across: 1.0, hydrostatic_correction: true}
fluid_blocks:
  - {min: [0.0, 0.0], max: [0.05, 0.05], hydrostatic: true}
output: {every: 0.01}
