# Start-up Couette flow: the fluid between a resting plate (y = 0) and a sliding one (y = L) that
# starts at once at U = 2.5e-5 m/s along x (the sliding plate is a block wall with a motion).
# Periodic along x. Exact: u = U y / L + sum_n 2 U (-1)^n / (n pi) sin(n pi y / L) exp(-n^2 pi^2 nu t / L^2);
# steady (linear) after a few L^2 / nu = 1 s. 40 particles across.
name: couette_moving_wall
dimension: 2
particles: {spacing: 2.5e-5, smoothing_ratio: 1.5}
fluid: {density: 1000.0, kinematic_viscosity: 1.0e-6}
equation_of_state: {form: quadratic, sound_speed: 1.25e-3}
scheme:
  artificial_viscosity: {coefficient: 0.0}
time: {end: 1.0}
domain: {min: [0.0, 0.0], max: [3.0e-4, 1.1e-3], periodic: [true, false]}
walls:
  - {type: plane, point: [0.0, 0.0], normal: [0.0, 1.0]}
  # the sliding plate: 4 layers of wall particles above the fluid (enough for h = 1.5 d0)
  - type: block
    min: [0.0, 1.0e-3]
    max: [3.0e-4, 1.1e-3]
    motion: {velocity: [2.5e-5, 0.0]}
# Mirror walls: the moving plate's no-slip condition is what sets this flow's error. Worst error over the
# fluid at t = 0.05 to 1 s, 10 / 20 / 40 across: 0.50 / 0.19 / 0.10 % of U, against 1.65 / 1.04 / 0.59 % with
# the paper's eq. (35) walls, at 1.1 to 2 times their time (docs/accuracy-vs-cost.md, "Walls").
# The paper's walls: --set wall_particles.treatment=paper
wall_particles: {layers: auto, spacing_across: 1.0, treatment: mirror}
fluid_blocks:
  - {min: [0.0, 0.0], max: [3.0e-4, 1.0e-3]}
output: {every: 0.05, diagnostics_every: 0.01}
reference: {velocity: 2.5e-5, length: 1.0e-3}
