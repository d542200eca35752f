# A water column collapsing in a closed box, in 3D: the quick start.
# 14,816 particles (2,000 fluid, 12,816 in the walls); about 4,000 steps, which take about a minute
# on 2 cores, compilation included (csph validate estimates the time on your machine).
# The sound speed, 50 m/s, is more than ten times the fastest flow (about 4 m/s, where the surge
# hits the far wall), so that the density stays within 3 % of the water's.
name: quickstart
description: 3D collapse of a water column in a box.
dimension: 3
particles: {spacing: 0.02, smoothing_ratio: 1.3}
fluid: {density: 1000.0, kinematic_viscosity: 1.0e-6}
equation_of_state: {form: tait, sound_speed: 50.0}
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
