# 2D Taylor-Green vortex in a periodic unit square (docs/validation.md): the velocity
# decays as exp(-8 pi^2 nu t / L^2). Re = U L / nu = 100.
name: taylor_green
dimension: 2
particles: {spacing: 0.02, smoothing_ratio: 1.5}
fluid: {density: 1000.0, kinematic_viscosity: 0.01}
# linear EOS without background pressure: the quadratic form's rest pressure c^2 rho0 / 2 acts as a
# large background pressure, whose discretisation noise swamps the vortex (docs/validation.md)
equation_of_state: {form: linear, sound_speed: 10.0}
scheme:
  artificial_viscosity: {coefficient: 0.0}
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  # without shifting the particles streak and clump and the vortex decays 26 % too fast (50 across)
  particle_shifting: {form: fickian, coefficient: 4.0}
time: {end: 1.0}
domain: {min: [0.0, 0.0], max: [1.0, 1.0], periodic: [true, true]}
fluid_blocks:
  - min: [0.0, 0.0]
    max: [1.0, 1.0]
    velocity: {type: taylor_green, amplitude: 1.0}
output: {every: 0.1, diagnostics_every: 0.02}
reference: {velocity: 1.0, length: 1.0}
