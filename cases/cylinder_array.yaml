# Newtonian flow through a periodic square array of cylinders (Morris, Fox & Zhu 1997; paper 4.1.1 (I);
# docs/validation.md). One cylinder of radius 0.02 m in a periodic 0.1 m x 0.1 m cell, the fluid driven by
# a body force F = 5e-5 m/s^2; Re about 0.03 as published. At steady state the mean (Darcy) velocity over
# the cell is compared with the Stokes drag of a square array (Sangani & Acrivos 1982):
#   U_darcy = F L^2 / (nu K(phi)),  K = 4 pi / (-ln(phi)/2 - 0.738 + phi - 0.887 phi^2 + 2.038 phi^3),
# phi = pi a^2 / L^2 = 0.126 (csph.analysis.references.cylinder_array_darcy_velocity).
# The paper uses 81 particles across: --set particles.spacing=0.0012345679
name: cylinder_array
description: Newtonian flow through a periodic square array of cylinders (Morris et al. 1997)
dimension: 2
# h = 1.5 d0: at 1.3 d0 the Morris viscous sum on the lattice is 2.6 % weak and the Darcy velocity 2 % high
particles: {spacing: 0.0025, smoothing_ratio: 1.5}     # 40 particles across the cell
fluid: {model: newtonian, density: 1000.0, kinematic_viscosity: 1.0e-4}   # eta = 0.1 Pa s
# the published c = 0.01 m/s leaves the viscous pressure nu U / a at 8 % of rho0 c^2: the density varies by
# 3 to 5 % and the flow does not settle (Darcy velocity +40 % at 40 s and rising); 0.05 m/s gives 0.3 %
equation_of_state: {form: linear, sound_speed: 0.05}
scheme:
  gradient: tsph
  artificial_viscosity: {coefficient: 0.0}
  # the cartesian lattice cut around the cylinder leaves gaps that the flow slowly rearranges: without
  # shifting the Darcy velocity drifts by 10 % over 300 s (docs/validation.md)
  particle_shifting: {form: fickian}
  # the fluid fills the periodic cell, so scheme.fluid_volume (auto) holds its volume: left free, the
  # mean density creeps up and the Darcy velocity with it falls 6 % by 300 s
# the velocity settles in about 12 Darcy relaxation times a^2 K / nu (40 s), the particles' arrangement
# around the cylinder in about 100 s (a particle takes 700 s to cross the cell)
time: {end: 150.0}
body_force: [5.0e-5, 0.0]
domain: {min: [0.0, 0.0], max: [0.1, 0.1], periodic: [true, true]}
walls:
  - {type: cylinder, centre: [0.05, 0.05], radius: 0.02, fluid: outside}
fluid_blocks:
  - {min: [0.0, 0.0], max: [0.1, 0.1]}
output: {every: 2.0}
reference: {velocity: 1.5e-4, length: 0.02}
