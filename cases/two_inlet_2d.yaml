# A plane (2D) analogue of the two-inlet fill (cases/two_inlet.yaml, paper section 5, Fig. 12-16): two
# slot jets of width D = 4 mm, L_x / 2 apart, enter a 5 x 7 cm box through its open top at U = 1 m/s and
# fall 7 cm onto its floor, where they fold (the plane form of coiling) and meet. The paper's XPP melt
# (lambda0b = 0.01 s, r = 0.8, beta0 = 0.3, alpha = 0.1): Re = U D / nu0 = 0.4, We = lambda0b U / D = 2.5.
# A 2D run costs minutes where the 3D one costs hours, so the Weissenberg sweep of the stability matrix
# (docs/stability.md) runs here:
#   We 0.01, 2.5, 25, 100:  --set fluid.modes.0.relaxation_time=4e-5 | 0.01 | 0.1 | 0.4
#   the log-conformation update:  --set scheme.polymer_stress_form=log_conformation
#   Newtonian at the same eta0:    --set fluid.model=newtonian --set fluid.solvent_ratio=null --set fluid.modes=null
# Resolution D / 8 here; coarse D / 4: --set particles.spacing=1e-3.
name: two_inlet_2d
description: Two plane XPP jets L_x/2 apart in a 5 x 7 cm box, Re = 0.4, We = 2.5 (2D analogue of Fig. 12-13)
dimension: 2
particles: {spacing: 5.0e-4, smoothing_ratio: 1.3}
fluid:
  model: xpp
  density: 1100.0
  kinematic_viscosity: 0.01
  solvent_ratio: 0.3
  modes:
    - {relaxation_time: 0.01, share: 1.0, stretch_ratio: 0.8, arms: 2, anisotropy: 0.1}
# the paper has c = 8 m/s; the jets hit the floor at sqrt(U^2 + 2 g L_z) = 1.55 m/s, so c = 15 m/s keeps Ma near 0.1
equation_of_state: {form: linear, sound_speed: 15.0}
scheme:
  viscous_form: split   # Morris's damping with a zero-traction free surface, so the jet can bend (docs/method.md)
  gradient: csph
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  particle_shifting: {form: fickian}
time: {end: 0.45}
body_force: [0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0], max: [0.05, 0.07], open: [+y]}
inlets:
  - {shape: circle, centre: [0.0125, 0.07], direction: [0, -1], diameter: 0.004, velocity: 1.0}
  - {shape: circle, centre: [0.0375, 0.07], direction: [0, -1], diameter: 0.004, velocity: 1.0}
output: {every: 0.01}
