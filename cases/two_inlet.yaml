# Two-inlet jet filling (paper section 5, Fig. 12-13): two round XPP jets of D = 4 mm, L_x / 2 apart,
# enter a 5 x 4 x 7 cm box through its open top at U = 1 m/s and fall L_z = 7 cm. The melt is the paper's
# XPP (lambda0b = 0.01 s, r = 0.8, beta0 = 0.3, alpha = 0.1): Re = U D / nu0 = 0.4, We = lambda0b U / D = 2.5.
# The Newtonian jets at the same eta0: cases/two_inlet_newtonian.yaml.
#
# The Re / We sweep of Fig. 14-16 (set nu0 = U D / Re and lambda0b = We D / U):
#   Re 0.4, 0.8, 4, 8:  --set fluid.kinematic_viscosity=0.01 | 0.005 | 0.001 | 0.0005
#   We 2.5, 25, 100:    --set fluid.modes.0.relaxation_time=0.01 | 0.1 | 0.4
#   the 4 x 4 x 7 and 5 x 5 x 7 cm boxes of Fig. 14-16:
#     --set walls.0.max=[0.04,0.04,0.07] --set inlets.0.centre=[0.01,0.02,0.07] --set inlets.1.centre=[0.03,0.02,0.07]
#     --set walls.0.max=[0.05,0.05,0.07] --set inlets.0.centre=[0.0125,0.025,0.07] --set inlets.1.centre=[0.0375,0.025,0.07]
# Resolution D / 8 here; the paper's is about D / 15 (--set particles.spacing=2.67e-4); coarse: 1e-3.
name: two_inlet
description: Two XPP jets L_x/2 apart in a 5 x 4 x 7 cm box, Re = 0.4, We = 2.5 (paper Fig. 12-13)
dimension: 3
particles: {spacing: 5.0e-4, smoothing_ratio: 1.3}
fluid:
  model: xpp
  density: 1100.0
  kinematic_viscosity: 0.01
  solvent_ratio: 0.3
  modes:
    - {relaxation_time: 0.01, share: 1.0, stretch_ratio: 0.8, arms: 2, anisotropy: 0.1}
# c = 20 m/s, not the paper's 8: the jets land on the floor at about 1.5 m/s (Mach 0.19 at c = 8), and at
# the default D / 8 the impact then stopped the run at t = 0.0617 s (density error 10.3 %, measured with
# either viscous treatment). At 20 m/s the impact peaks at 3.1 % and falls back to 0.3 % by t = 0.07 s.
# The paper's value: --set equation_of_state.sound_speed=8
equation_of_state: {form: linear, sound_speed: 20.0}
scheme:
  viscous_form: stress  # paper eq. 17: a zero-traction free surface, so the jet can buckle; docs/scenes.md
  gradient: csph
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  particle_shifting: {form: fickian}
# the extrapolated midpoint, one evaluation a step: its viscous limit (a third of the predictor-corrector's,
# 5.9e-6 s) sets a step 23 % shorter than the acoustic one, at half the cost; a simulated second costs half
# the predictor-corrector's (measured at t = 0.05 s, docs/performance.md). Implicit viscosity would take the
# acoustic step at about the predictor-corrector's cost: --set time.viscosity=implicit
time: {end: 0.45, integrator: extrapolated_midpoint}
body_force: [0.0, 0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0, 0.0], max: [0.05, 0.04, 0.07], open: [+z]}
inlets:
  - {shape: circle, centre: [0.0125, 0.02, 0.07], direction: [0, 0, -1], diameter: 0.004, velocity: 1.0}
  - {shape: circle, centre: [0.0375, 0.02, 0.07], direction: [0, 0, -1], diameter: 0.004, velocity: 1.0}
output: {every: 0.01}
