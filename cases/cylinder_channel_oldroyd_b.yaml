# Oldroyd-B flow past a periodic array of cylinders confined in a channel (paper 4.1.1 (II), Fig. 5-7;
# Liu et al. 1998, Quesada & Ellero 2012; docs/validation.md). Cylinders of radius r_c = 0.02 m on the
# centreline of a channel of half height L_H = 0.04 m (blockage 0.5), L_c = Lr r_c apart along the
# periodic x axis, the fluid driven by a body force F. eta0 = 0.1 Pa s, beta0 = 0.2.
# We = lambda U / r_c and Re = U r_c / nu0 with U the mean velocity (flow rate over channel height). The paper
# gives U = 1.2e-4 m/s, Re = 0.024, We = 0.06 and F = 5e-5 m/s^2, which do not hold together: at F = 5e-5 the
# mean velocity of this geometry is 1.2e-5 m/s (csph, and the finite-difference Stokes solve of
# studies/cylinder_stokes_reference.py, within 2 %). So this case keeps U, Re and We and takes the force that
# drives that U, F = 4.9e-4 m/s^2; lambda = 10 s gives We = 0.06.
#   Lr = 2.5 (the default, L_c = 0.05 m) or Lr = 6 (L_c = 0.12 m):
#     --set domain.max=[0.12,0.08] --set fluid_blocks.0.max=[0.12,0.08] --set walls.2.centre=[0.06,0.04]
#   We = 0.6 or 1:   --set fluid.modes.0.relaxation_time=100   (or 166.67), and time.end about 5 lambda;
#     or, at 1/10 of the steps, raise U instead (Re 0.24 or 0.4; studies/cylinder_vortex.py does this):
#     --set body_force=[4.9e-3,0] --set equation_of_state.sound_speed=0.2   (8.2e-3 and 0.26 for We 1)
#     At We 1 the flow swings from one gap to the other at coarse spacings (more flow above the cylinder
#     than below, or the reverse, by 14, 9, 0.7, 0.5 % on average over t = 50-150 s at 48, 64, 96, 128
#     particles across the channel at Lr = 6, though by up to 5 % at every spacing tried during the
#     start-up). Its velocity profiles change by 6 to 16 % a step up to 96 across and by 1.9 to 2.9 % from
#     96 to 128, its stress profiles by 2.6 to 15 % (docs/validation.md): take 96 across or more, and
#     delta-SPH diffusion (--set scheme.density_diffusion.form=delta_sph). Shifting moves every particle here,
#     voids included (particle_shifting.free_surface: auto, as this flow has no free surface).
#   the paper's 71 particles across the channel: --set particles.spacing=0.0011267606
#   the log-conformation update (docs/models.md): --set scheme.polymer_stress_form=log_conformation
name: cylinder_channel_oldroyd_b
description: Oldroyd-B flow past a periodic array of cylinders in a channel, Lr = 2.5, We = 0.06
dimension: 2
particles: {spacing: 0.0025, smoothing_ratio: 1.3}   # 32 across the channel
fluid:
  model: oldroyd_b
  density: 1000.0
  kinematic_viscosity: 1.0e-4      # eta0 = 0.1 Pa s
  solvent_ratio: 0.2
  modes:
    - {relaxation_time: 10.0, share: 1.0}
# the published c = 0.02 m/s leaves the viscous pressures at several % of rho0 c^2 (see cylinder_array.yaml)
equation_of_state: {form: linear, sound_speed: 0.1}
scheme:
  gradient: csph
  artificial_viscosity: {coefficient: 0.0}
  # No density diffusion: this flow has no free surface and runs at Ma 0.001, and the Molteni-Colagrossi
  # term's flux near the walls (about zeta h lap(p) / c0) halves the weak eddy between the cylinders at
  # c0 = 0.063; without it the eddy matches the finite-difference Stokes solve to 4 % (docs/validation.md).
  # The paper's scheme has it: --set scheme.density_diffusion.form=molteni_colagrossi
  density_diffusion: {form: none}
  particle_shifting: {form: fickian}
  # The validation figures of this case (docs/validation.md, docs/stability.md) are measured with the fluid
  # volume free. Held (scheme.fluid_volume: held, or auto) the Newtonian flow rate with CSPH is 0.20 %
  # off the Stokes solve at 32 across (0.38 % free) and the largest density error at 16 across 0.21 %
  # (2.2 % free); the Oldroyd-B figures are not yet measured that way
  fluid_volume: free
time: {end: 60.0}                  # 6 relaxation times
body_force: [4.9e-4, 0.0]
domain: {min: [0.0, 0.0], max: [0.05, 0.08], periodic: [true, false]}
walls:
  - {type: plane, point: [0.0, 0.0], normal: [0.0, 1.0]}
  - {type: plane, point: [0.0, 0.08], normal: [0.0, -1.0]}
  - {type: cylinder, centre: [0.025, 0.04], radius: 0.02, fluid: outside}
fluid_blocks:
  - {min: [0.0, 0.0], max: [0.05, 0.08]}
output: {every: 5.0}
reference: {velocity: 1.2e-4, length: 0.02}
