# A polymer-melt jet coiling: the round jet of cases/jet_coiling.yaml (D = 4 mm at U = 1 m/s, falling
# L_z = 7 cm onto the floor of a 5 x 5 x 7 cm box) with the viscosity of a melt, nu0 = 1 m^2/s
# (eta0 = 1100 Pa s): Re = U D / nu0 = 0.004. A jet this viscous buckles and coils on the floor as the
# Newtonian one does (Cruickshank: Re below about 1.2 and L_z / D above about 7.2).
#
# The explicit viscous limit 0.125 h^2 / nu0 would be 9.4e-8 s at the default D / 6, 38 times below the
# acoustic limit 3.6e-6 s, and it falls with h^2: the explicit run needs 4.8 million steps to t = 0.45 s
# (csph validate --set time.viscosity=explicit --set time.integrator=predictor_corrector), against 126,686.
# Implicit solvent viscosity (time.viscosity: implicit) solves the viscous term each step, so the acoustic
# limit sets the step, and with it the one-evaluation extrapolated midpoint costs about half of the
# predictor-corrector a step (docs/method.md, implicit solvent viscosity; docs/performance.md).
#
# Resolution: the default D / 6 (0.67 mm); a coarse look at D / 4:
#   csph run cases/jet_coiling_melt.yaml --set particles.spacing=1e-3
name: jet_coiling_melt
description: Newtonian melt jet coiling, nu0 = 1 m^2/s, Re = 0.004, L_z/D = 17.5, implicit viscosity
dimension: 3
particles: {spacing: 6.667e-4, smoothing_ratio: 1.3}
fluid: {model: newtonian, density: 1100.0, kinematic_viscosity: 1.0}
# c = 60 m/s, not the Newtonian jet's 20: in a melt the viscous stresses, not the speed, compress the fluid.
# The falling thread stretches at about g / U = 10 1/s, a Trouton stress 3 eta0 g / U = 3.3e4 Pa, which is
# 7.5 % of rho0 c^2 at c = 20 m/s (measured at D / 4: the density error passed 10 % at t = 0.067 s) and
# 0.8 % at c = 60 m/s (weak compressibility wants c^2 >= nu U / (L delta), Morris et al. 1997)
equation_of_state: {form: linear, sound_speed: 60.0}
scheme:
  viscous_form: stress  # paper eq. 17: a zero-traction free surface, so the jet can buckle
  gradient: csph
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  particle_shifting: {form: fickian}
time: {end: 0.45, viscosity: implicit, integrator: extrapolated_midpoint}
body_force: [0.0, 0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0, 0.0], max: [0.05, 0.05, 0.07], open: [+z]}
# the lateral kicks (5 % of U per released layer) break the jet's symmetry; the melt damps them within a step
inlets:
  - {shape: circle, centre: [0.025, 0.025, 0.07], direction: [0, 0, -1], diameter: 0.004, velocity: 1.0,
     perturbation: {amplitude: 0.05, seed: 1}}
output: {every: 0.01}
