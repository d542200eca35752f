# A mould from an STL surface: an L-shaped cavity (a deep well 25 mm wide beside a shallow step 35 mm
# long, 30 mm across), drawn in millimetres (cases/meshes/step_mould.stl), filled from a nozzle above the
# well. `scale: 0.001` reads the file's millimetres as metres; the file path is relative to this file.
# Check the mould first: csph preview cases/stl_mould.yaml
name: stl_mould
description: Filling an L-shaped STL mould from a nozzle
dimension: 3
particles: {spacing: 1.0e-3, smoothing_ratio: 1.3}
fluid: {model: newtonian, density: 1000.0, kinematic_viscosity: 1.0e-3}
equation_of_state: {form: linear, sound_speed: 15.0}
scheme:
  viscous_form: split   # Morris's damping with a zero-traction free surface, so the jet can bend (docs/method.md)
  density_diffusion: {form: delta_sph, coefficient: 0.1}
time: {end: 0.3}
body_force: [0.0, 0.0, -9.81]
walls:
  - {type: stl, file: meshes/step_mould.stl, scale: 0.001}
inlets:
  # a nozzle 6 mm wide on the well's top (the mould is closed: the reservoir feeds through the hole it
  # cuts in the top wall)
  - {shape: circle, centre: [0.0125, 0.015, 0.04], direction: [0, 0, -1], diameter: 0.006, velocity: 0.5}
output: {every: 0.02}
