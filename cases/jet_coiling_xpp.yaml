# Single-inlet jet coiling (paper 4.2, example 2, Fig. 10): a round jet of D = 4 mm enters a
# 5 x 5 x 7 cm box through the centre of its open top at U = 1 m/s and falls L_z = 7 cm onto the floor.
# Re = U D / nu0 = 0.4 (the paper's printed Re lacks the velocity), L_z / D = 17.5: a viscous jet this slow
# and this long buckles and coils on the floor (Cruickshank: Re below about 1.2 and H / D above about 7.2;
# the paper's guide Re < 0.5, L_z / D > 10).
# The XPP melt of the paper (lambda0b = 0.01 s, r = 0.8, beta0 = 0.3, alpha = 0.1; We = 2.5); the Newtonian
# jet at the same eta0 is cases/jet_coiling.yaml. The paper (5.1) finds the XPP jet reaches the floor sooner.
#
# Resolution: the default D / 8 (0.5 mm) puts 52 particles in the nozzle's exit; the paper's run
# (307,749 particles, 90,000 steps of 5e-6 s) corresponds to about D / 15:
#   csph run cases/jet_coiling_xpp.yaml --set particles.spacing=2.67e-4
# A coarse look (D / 4, minutes on 2 cores):
#   csph run cases/jet_coiling_xpp.yaml --set particles.spacing=1e-3
name: jet_coiling_xpp
description: XPP jet coiling, single inlet, Re = 0.4, We = 2.5, L_z/D = 17.5 (paper Fig. 10)
dimension: 3
particles: {spacing: 5.0e-4, smoothing_ratio: 1.3}
fluid:
  model: xpp
  density: 1100.0
  kinematic_viscosity: 0.01   # eta0 = 11 Pa s
  solvent_ratio: 0.3
  modes:
    # lambda0b = 0.01 s: We = 2.5; r = lambda0s / lambda0b = 0.8; q = 2 arms (the paper does not give q)
    - {relaxation_time: 0.01, share: 1.0, stretch_ratio: 0.8, arms: 2, anisotropy: 0.1}
# c = 20 m/s, not the paper's 8: the jet reaches the floor at 1.54 m/s (Mach 0.19 at c = 8), and at the
# default D / 8 the impact then stops the run at t = 0.061 s (density error 10.1 %, measured). At 20 m/s
# (Mach 0.08) the impact stays below 1 %; the acoustic limit (8.1e-6 s at D / 8) sets the step, the solvent's
# viscous limit being 1.76e-5 s (at c = 8 the two are about equal). The paper's value: --set equation_of_state.sound_speed=8
equation_of_state: {form: linear, sound_speed: 20.0}
scheme:
  viscous_form: stress  # paper eq. 17: a zero-traction free surface, so the jet can buckle; docs/scenes.md
  gradient: csph
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  particle_shifting: {form: fickian}
time: {end: 0.45}                      # the paper's 90,000 steps of 5e-6 s
body_force: [0.0, 0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0, 0.0], max: [0.05, 0.05, 0.07], open: [+z]}
# The lateral kicks (5 % of U per released layer, docs/scenes.md) seed the buckling, as in cases/jet_2d.yaml:
# without them the D / 4 Newtonian jet (cases/jet_coiling.yaml) in this box lays its contact point 0.53 D
# off the axis at most (amplitude over t = 0.15 to 0.45 s), with them 1.08 D (csph run cases/jet_coiling.yaml
# --set particles.spacing=1e-3, then csph info). No seed: --set inlets.0.perturbation=null
inlets:
  - {shape: circle, centre: [0.025, 0.025, 0.07], direction: [0, 0, -1], diameter: 0.004, velocity: 1.0,
     perturbation: {amplitude: 0.05, seed: 1}}
output: {every: 0.01}
