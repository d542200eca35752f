# A water column collapsing in a closed box, in 3D: the quick start.
# About 9,000 particles; runs in about a minute on 2 cores, compilation included.
name: quickstart
description: 3D collapse of a water column in a box.
dimension: 3
particles: {spacing: 0.02, smoothing_ratio: 1.3}
fluid: {density: 1000.0, kinematic_viscosity: 1.0e-6}
equation_of_state: {form: tait, sound_speed: 30.0}
scheme:
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  artificial_viscosity: {coefficient: 0.1, alpha: 0.2}
time: {end: 0.5}
body_force: [0.0, 0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0, 0.0], max: [0.8, 0.2, 0.5]}
wall_particles: {layers: auto, spacing_across: 1.0, hydrostatic_correction: true}
fluid_blocks:
  - {min: [0.0, 0.0, 0.0], max: [0.2, 0.2, 0.4], hydrostatic: true}
output: {every: 0.05}
