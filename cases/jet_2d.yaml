# A plane (2D) Newtonian jet folding on the floor: the plane analogue of jet coiling
# (cases/jet_coiling.yaml, paper 4.2, Fig. 10; Tome & McKee 1999 for plane jets). A slot jet of width
# D = 4 mm enters a 5 x 7 cm box through its open top at U = 1 m/s and falls L_z = 7 cm onto the floor:
# rho0 = 1100 kg/m^3, nu0 = 0.01 m^2/s, Re = U D / nu0 = 0.4, L_z / D = 17.5. The column is compressed
# from the floor up and folds from side to side (buckles) once it has piled up; at Re = 40
# (--set fluid.kinematic_viscosity=1e-4) it stays straight and splashes.
#
# The viscosity is the split form: Morris's Laplacian plus the stress form of div(eta L^T). The Laplacian
# (morris) form alone takes the jet's surface as one of zero normal velocity gradient instead of zero
# traction, which stiffens the column against bending, and the same jet with it stays straight; the
# paper's stress form (eq. 17) folds too, but leaves an odd-even velocity mode undamped next to walls
# (docs/method.md, docs/scenes.md). The inlet's lateral kicks
# (5 % of U per released layer) seed the instability, which a jet on a lattice symmetric about its axis
# would otherwise lack.
#
# Default D / 8: 255 s on one thread. Coarse D / 4, 45 s (the test in tests/test_jet_buckling.py):
#   csph run cases/jet_2d.yaml --set particles.spacing=1e-3
name: jet_2d
description: Plane Newtonian jet folding on the floor, Re = 0.4, L_z/D = 17.5 (2D analogue of Fig. 10)
dimension: 2
particles: {spacing: 5.0e-4, smoothing_ratio: 1.3}
fluid: {model: newtonian, density: 1100.0, kinematic_viscosity: 0.01}
# the jet reaches the floor at about 1.5 m/s: c = 15 m/s keeps Ma near 0.1
equation_of_state: {form: linear, sound_speed: 15.0}
scheme:
  gradient: csph
  viscous_form: split
  density_diffusion: {form: delta_sph, coefficient: 0.1}
  particle_shifting: {form: fickian}
time: {end: 0.45}
body_force: [0.0, -9.81]
walls:
  - {type: box, min: [0.0, 0.0], max: [0.05, 0.07], open: [+y]}
inlets:
  - shape: circle
    centre: [0.025, 0.07]
    direction: [0, -1]
    diameter: 0.004
    velocity: 1.0
    perturbation: {amplitude: 0.05, seed: 1}
output: {every: 0.01}
