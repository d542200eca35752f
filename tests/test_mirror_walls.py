"""Mirror walls (wall_particles.treatment: mirror): the mirror points of each wall type, the interpolation's
exactness for quadratic fields, the viscous force next to a plane wall, start-up Poiseuille's convergence, the
diagnostics, restarts and the cases it refuses."""

from __future__ import annotations

import numpy as np
import pytest

from csph.bench import bench_case
from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.errors import CaseError
from csph.scene.walls import Region, wall_geometries
from csph.sph.kinds import FLUID, WALL
from tests.helpers import CASES, poiseuille_error, sim_of


def region_of(dim, lo=-1.0, hi=2.0, periodic=None):
    return Region(np.full(dim, lo), np.full(dim, hi), np.zeros(dim, bool) if periodic is None else np.asarray(periodic))


def box3d_case(particles=3000, *, viscous_form="morris", treatment="mirror", **changes):
    data = bench_case(particles, viscous_form=viscous_form).model_dump(exclude_unset=True)
    data["wall_particles"] = {"treatment": treatment}
    data.update(changes)
    return type(bench_case(10)).model_validate(data)


# ------------------------------------------------------------------------------------------------------------
# the mirror points


def test_a_box_mirrors_its_faces_and_reflects_its_corners_through_the_corner_point():
    case = box3d_case(500)
    (box,) = wall_geometries(case)
    points = np.array([[0.5, 0.5, -0.05], [-0.02, 0.5, 0.5], [-0.02, -0.03, 0.5], [1.04, -0.01, 1.02]])
    mirrored = box.reflect(points, region_of(3))
    assert np.allclose(mirrored, [[0.5, 0.5, 0.05], [0.02, 0.5, 0.5], [0.02, 0.03, 0.5], [0.96, 0.01, 0.98]])


def test_every_mirror_point_of_a_closed_box_lies_in_the_fluid_at_twice_its_depth():
    sim = Simulation(box3d_case(500))
    s = sim.state
    walls = s.kind == WALL
    x = s.position[walls]
    m = x + s.mirror_offset[walls]
    assert np.all((m > 0.0) & (m < 1.0)), "a mirror point outside the box"
    # per axis: the reflection across each face the particle lies beyond, the identity along the others
    expected = np.where(x < 0.0, -x, np.where(x > 1.0, 2.0 - x, x))
    assert np.allclose(m, expected, atol=1e-12)
    # fluid and reserve rows carry a zero offset, never read
    assert not s.mirror_offset[~walls].any()


def test_curved_walls_mirror_along_their_radius_and_across_closed_ends():
    container = load_case(CASES / "ring_fill.yaml").case
    geometries = {g.spec.fluid if g.type == "cylinder" else g.type: g for g in wall_geometries(container)}
    region = region_of(container.dimension, -10.0, 10.0)
    for fluid, g in geometries.items():
        if g.type != "cylinder":
            continue
        centre = np.asarray(g.spec.centre, float)
        radius = g.spec.radius
        depth = 0.3 * container.particles.spacing
        outward = np.zeros(container.dimension)
        outward[0] = 1.0
        behind = radius + depth if fluid == "inside" else radius - depth
        mirrored = g.reflect((centre + behind * outward)[None, :], region)[0]
        front = radius - depth if fluid == "inside" else radius + depth
        assert np.allclose(mirrored, centre + front * outward, atol=1e-12), (fluid, mirrored)


def test_a_sphere_mirrors_radially():
    case = box3d_case(500, walls=[{"type": "box", "min": [0, 0, 0], "max": [1.0, 1.0, 1.0]},
                                  {"type": "sphere", "centre": [0.5, 0.5, 0.5], "radius": 0.2}])
    sphere = wall_geometries(case)[1]
    direction = np.array([1.0, 2.0, 2.0]) / 3.0
    mirrored = sphere.reflect((0.5 + 0.15 * direction)[None, :], region_of(3))[0]
    assert np.allclose(mirrored, 0.5 + 0.25 * direction)


def test_a_point_behind_two_walls_is_reflected_across_both():
    """A plane's own reflection leaves a particle behind a second wall on that wall's solid side (two planes at
    an edge); the sweep over the walls reflects it across that one too, so through the edge."""
    from csph.scene.mirror import mirror_offsets

    case = load_case(CASES / "poiseuille_newtonian.yaml",
                     ["domain.periodic=[false, false]", "walls.1={type: plane, point: [0.0, 0.0], normal: [1.0, 0.0]}",
                      "wall_particles.treatment=mirror"]).case
    walls = wall_geometries(case)
    points = np.array([[-2e-5, -3e-5], [1e-4, -3e-5], [-2e-5, 1e-4]])
    owner = np.array([0, 0, 1])
    mirrored = points + mirror_offsets(walls, owner, points, region_of(2, -1.0, 1.0), case.particles.spacing)
    assert np.allclose(mirrored, [[2e-5, 3e-5], [1e-4, 3e-5], [2e-5, 1e-4]], atol=1e-15)


# ------------------------------------------------------------------------------------------------------------
# the interpolation


def test_ghost_velocity_and_pressure_continue_a_shear_profile_and_the_hydrostatic_pressure_exactly():
    """In the 3D box, a shear flow u = (z (1.5 - z), 0.3 z (2 - z), 0) over the floor and the hydrostatic pressure:
    where the fit is quadratic, the floor's wall particles take the profile's value u(-d) (the quadratic through
    the wall's velocity and the fluid's value and slope at the mirror point), and every wall particle the
    pressure rho g (H - z_w), to round-off, from the fluid particles alone; a wall particle's normal velocity is
    the odd mirror of the fluid's."""
    sim = Simulation(box3d_case(3000))
    s = sim.state
    fluid = s.kind == FLUID
    x = s.position

    def shear(z):
        return np.stack([z * (1.5 - z), 0.3 * z * (2.0 - z), np.zeros_like(z)], axis=1)

    # the pressure at rest (a shear flow into the side walls would blend eq. (35)'s pressure in there)
    s.velocity[:] = 0.0
    sim.system.evaluate()
    g = 9.81
    s.pressure[fluid] = 1000.0 * g * (0.8 - x[fluid, 2])
    sim.system.refresh_wall_values()
    rows = sim.system.active_rows
    fitted = (s.kind[:rows] == WALL) & (s.mirror_fell_back[:rows] == 0)
    assert fitted.sum() > 500
    xw = x[:rows][fitted]
    assert np.abs(s.pressure[:rows][fitted] - 1000.0 * g * (0.8 - xw[:, 2])).max() < 1e-9 * 1000.0 * g
    s.velocity[fluid] = shear(x[fluid, 2])
    sim.system.refresh_wall_values()
    fitted = (s.kind[:rows] == WALL) & (s.mirror_fell_back[:rows] == 0)
    xw = x[:rows][fitted]
    inside = np.all((xw[:, :2] > 0.15) & (xw[:, :2] < 0.85), axis=1)  # the floor, away from the side walls
    floor = np.flatnonzero(fitted)[inside & (xw[:, 2] < 0.0)]
    assert len(floor) > 100
    assert np.abs(s.no_slip_velocity[floor] - shear(x[floor, 2])).max() < 1e-9


def test_fluid_moving_onto_a_wall_blends_its_pressure_into_eq_35s():
    """Uniform fluid falling onto the 3D box's floor at an angle: a floor row's fit takes the hydrostatic pressure
    exactly, and as the fluid's velocity turns onto the floor, a share of eq. (35)'s pressure (the paper walls'
    value of the same state) that rises linearly from PRESSURE_BLEND_START to PRESSURE_BLEND_END of its speed
    moving onto the wall; past APPROACH the row keeps eq. (35)'s ghost velocity (fell_back 2)."""
    from csph.sph.mirror_walls import APPROACH, PRESSURE_BLEND_END, PRESSURE_BLEND_START

    g = 9.81
    walls = {treatment: Simulation(box3d_case(3000, treatment=treatment)) for treatment in ("mirror", "paper")}
    for onto in (0.05, 0.15, 0.25, 0.5):
        values = {}
        for treatment, sim in walls.items():
            s = sim.state
            fluid = s.kind == FLUID
            s.velocity[:] = 0.0
            s.velocity[fluid] = [np.sqrt(1.0 - onto**2), 0.0, -onto]  # 1 m/s, onto * 1 m/s down
            s.pressure[fluid] = 1000.0 * g * (0.8 - s.position[fluid, 2])
            sim.system.refresh_wall_values()
            values[treatment] = s.pressure.copy()
        s = walls["mirror"].state
        rows = walls["mirror"].system.active_rows
        x = s.position[:rows]
        floor = ((s.kind[:rows] == WALL) & (x[:, 2] < 0.0) & np.all((x[:, :2] > 0.15) & (x[:, :2] < 0.85), axis=1)
                 & np.isin(s.mirror_fell_back[:rows], (0, 2)))  # quadratic fits (and rows no fluid reads left out)
        assert floor.sum() > 100
        share = min(max((onto - PRESSURE_BLEND_START) / (PRESSURE_BLEND_END - PRESSURE_BLEND_START), 0.0), 1.0)
        exact = 1000.0 * g * (0.8 - x[floor, 2])
        paper = values["paper"][:rows][floor]
        assert np.abs(paper - exact).max() > 1.0  # eq. (35)'s pressure differs from the exact one: the test can see
        expected = share * paper + (1.0 - share) * exact
        assert np.abs(values["mirror"][:rows][floor] - expected).max() < 1e-9 * 1000.0 * g
        assert np.all(s.mirror_fell_back[:rows][floor] == (2 if onto > APPROACH else 0))


def poiseuille(n_across, treatment, *overrides):
    L = 1e-3
    d0 = L / n_across
    return sim_of("poiseuille_newtonian.yaml", f"particles.spacing={d0}", f"domain.max=[{12 * d0!r}, {L!r}]",
                  f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]", f"wall_particles.treatment={treatment}", *overrides)


def test_binning_only_the_window_that_holds_the_fluid_gives_the_whole_grid_s_values():
    """The fluid of a half-filled 3D box is binned in the window of cells that holds it (widened by three cells):
    the wall values equal, bit for bit, those of binning the whole grid, and the window leaves out most cells."""
    from csph.sph.mirror_walls import FluidCells, MirrorFields, MirrorValues, bin_fluid, fluid_window

    data = box3d_case(3000).model_dump(exclude_unset=True)
    data["fluid_blocks"][0]["max"][2] = 0.4
    sim = Simulation(type(box3d_case(10)).model_validate(data))
    system = sim.system
    s = system.state
    rng = np.random.default_rng(5)
    s.velocity[s.kind == FLUID] = rng.normal(size=(int((s.kind == FLUID).sum()), 3))
    system.evaluate()
    g = system.mirror_grid
    rows = system.active_rows
    values = []
    for whole in (True, False):
        if whole:
            first, window = np.zeros(3, dtype=np.int64), g.n_cells.copy()
        else:
            first, window = fluid_window(s.position, s.kind, s.n, g.lower, g.cell_size, g.n_cells, g.periodic)
            assert np.prod(window) < 0.75 * np.prod(g.n_cells)
        cell_start, order, most = bin_fluid(s.position, s.kind, s.n, g.lower, g.cell_size, g.n_cells, first, window,
                                            g.periodic)
        pressure, ghost = s.pressure.copy(), s.no_slip_velocity.copy()
        fell_back = s.mirror_fell_back.copy()
        system.mirror_values(MirrorFields(s.position, s.velocity, s.density, s.mass, s.pressure, s.kind,
                                          s.mirror_offset, s.free_slip, system.neighbours.start,
                                          system.hydrostatic_gradient),
                             FluidCells(g.lower, g.cell_size, g.n_cells, first, window, g.periodic, cell_start, order,
                                        5 ** 3 * most, 16), rows, system.kernel_support(),
                             MirrorValues(pressure, ghost, np.zeros((0, 0, 0)), fell_back))
        values.append((pressure, ghost, fell_back))
    assert (values[0][2][:rows] < 2).sum() > 500
    for whole, window in zip(values[0], values[1]):
        assert np.array_equal(whole, window)


def test_the_viscous_force_next_to_a_plane_wall_is_that_of_the_interior():
    """The steady parabola u = F y (L - y) / (2 nu) on the lattice: the viscous force balances F to the same
    fraction (the Morris sum's lattice error at h = 1.5 d0, 0.26 %) in the first fluid row as in the middle
    with mirror walls; eq. (35)'s walls are off by 0.81 F in the first row at 20 across and 2.1 F at 40 (measured),
    an error that grows as 1 / h."""
    L, nu, F = 1e-3, 1e-6, 2e-4
    residual = {}
    for treatment in ("paper", "mirror"):
        for n in (20, 40):
            sim = poiseuille(n, treatment)
            s = sim.state
            fluid = s.kind == FLUID
            y = s.position[fluid, 1]
            s.velocity[fluid, 0] = F / (2 * nu) * y * (L - y)
            sim.system.evaluate()
            a = s.acceleration[fluid, 0] / F
            row = np.round(y * n / L - 0.5).astype(int)
            residual[treatment, n] = (a[row == 0].mean(), a[row == n // 2].mean())
    for n in (20, 40):
        first, middle = residual["mirror", n]
        assert abs(middle) < 0.005 and abs(first - middle) < 1e-3, residual
    assert residual["paper", 40][0] < -1.5 and residual["paper", 20][0] < -0.5, residual


def viscous_acceleration(sim, velocity):
    """The fluid's acceleration with `velocity` (its fluid rows) set and its density at rest, so that there is no
    pressure and the acceleration is the viscous one (with the walls' values for that velocity)."""
    s = sim.state
    fluid = s.kind == FLUID
    s.velocity[fluid] = velocity
    s.density[fluid] = sim.case.fluid.density
    sim.system.evaluate()
    return s.acceleration[fluid]


def test_a_profile_with_a_third_derivative_leaves_the_wall_row_first_order():
    """u = y (L^2 - y^2) / L^3, whose third derivative is -6 / L^3 everywhere: the quadratic through the wall's
    velocity and the fit's value and slope at the mirror point is off by about u''' d^3 at a wall particle d
    behind the wall, and the quadratic fit itself by as much, which Morris's sum divides by h^2. The bottom row's
    viscous force is -0.61, -0.30 and -0.15 % of the largest u'' off at 10, 20 and 40 across with mirror walls:
    first order, a hundred times below eq. (35)'s walls (-21, -43 and -86 %, growing as 1 / h)."""
    L, nu = 1e-3, 1e-6
    bottom = {}
    for treatment in ("paper", "mirror"):
        for n in (10, 20, 40):
            sim = poiseuille(n, treatment)
            y = sim.state.position[sim.state.kind == FLUID, 1]
            velocity = np.stack([y * (L * L - y * y) / L**3, np.zeros_like(y)], axis=1)
            error = (viscous_acceleration(sim, velocity)[:, 0] + 6 * nu * y / L**3) / (6 * nu / L**2)
            bottom[treatment, n] = error[y < L / n].mean()
    mirror = np.array([bottom["mirror", n] for n in (10, 20, 40)])
    assert np.all(np.abs(mirror) < [0.007, 0.0035, 0.0018]), bottom
    assert np.all(np.abs(mirror[:-1] / mirror[1:]) > 1.8), bottom
    assert np.all(np.array([bottom["paper", n] for n in (10, 20, 40)]) < [-0.15, -0.3, -0.6]), bottom


def test_the_viscous_force_next_to_a_curved_wall_converges_with_mirror_walls():
    """Spin-down's slowest mode u_theta = J1(j11 r / R), which vanishes on the container's wall, on its rings at
    h = 1.3 d0: the viscous acceleration against nu (u'' + u' / r - u / r^2) = -nu (j11 / R)^2 u, in % of its
    largest value. In the fluid ring next to the wall mirror walls are +2.41, +0.72 and +0.22 % off at 10, 20 and
    40 rings (order 1.7); eq. (35)'s walls -31.7, -59.8 and -113 %, an error that grows as 1 / h. From two
    rings in, the error is the ring lattice's, the same with either wall (+2.7, +1.0 and +0.44 % at depth 2 to
    3 d0: Morris's sum at h = 1.3 d0, which sets spin-down's error with mirror walls; docs/walls.md)."""
    from csph.analysis.references import bessel_j, bessel_j1_zeros

    k = bessel_j1_zeros(1)[0]
    first, second = {}, {}
    for treatment in ("paper", "mirror"):
        for rings in (10, 20, 40):
            sim = sim_of("spin_down.yaml", f"particles.spacing={1.0 / rings!r}", f"wall_particles.treatment={treatment}")
            x = sim.state.position[sim.state.kind == FLUID]
            r = np.hypot(x[:, 0], x[:, 1])
            along = np.stack([-x[:, 1], x[:, 0]], axis=1) / np.maximum(r, 1e-12)[:, None]
            acceleration = viscous_acceleration(sim, bessel_j(1, k * r)[:, None] * along)
            exact = -0.1 * k * k * bessel_j(1, k * r)
            error = ((acceleration * along).sum(axis=1) - exact) / np.abs(exact).max()
            depth = (1.0 - r) * rings
            first[treatment, rings] = error[depth < 1].mean()
            second[treatment, rings] = error[(depth >= 2) & (depth < 3)].mean()
    mirror = np.array([first["mirror", n] for n in (10, 20, 40)])
    assert np.all(np.abs(mirror) < [0.03, 0.01, 0.003]), first
    assert np.all(np.log2(np.abs(mirror[:-1] / mirror[1:])) > 1.5), first
    paper = np.array([first["paper", n] for n in (10, 20, 40)])
    assert np.all(paper < [-0.25, -0.5, -1.0]), first
    for n in (10, 20, 40):
        assert second["mirror", n] == pytest.approx(second["paper", n], abs=1e-12), second


def test_the_ghost_velocity_at_a_convex_wall_is_third_order():
    """u = (r - a)(R - r) e_theta on the rings of an annulus a = 0.4 < r < R = 1 (a cylinder obstacle inside a
    round container), h = 1.3 d0. Its profile along each normal is a parabola, but its Cartesian components
    (u_x = -(r - a)(R - r) y / r) are not polynomials, so the quadratic fit at the mirror point is exact only to
    third order: the ghost velocity of the obstacle's first wall ring is -1.55, -0.20 and -0.024 % of the
    largest |u| off at 10, 20 and 40 rings across the gap. Over Morris's sum, which divides by h^2, that leaves
    the viscous force of the fluid ring next to the obstacle at first order: -10.1, -5.4 and -2.5 % of its
    largest value (the interior's, two rings in: +1.4 to +2.2 %; docs/walls.md)."""
    a, R = 0.4, 1.0
    ghost, first = [], []
    for rings in (10, 20, 40):
        d0 = (R - a) / rings
        sim = sim_of("spin_down.yaml", f"particles.spacing={d0!r}", "wall_particles.treatment=mirror",
                     "walls=[{type: cylinder, centre: [0.0, 0.0], radius: 1.0, fluid: inside}, "
                     f"{{type: cylinder, centre: [0.0, 0.0], radius: {a}, fluid: outside}}]",
                     f"fluid_blocks.0.inner_radius={a}", "fluid_blocks.0.velocity=null")
        s = sim.state
        x = s.position
        r = np.hypot(x[:, 0], x[:, 1])
        along = np.stack([-x[:, 1], x[:, 0]], axis=1) / r[:, None]
        profile = (r - a) * (R - r)
        fluid = s.kind == FLUID
        acceleration = viscous_acceleration(sim, profile[fluid, None] * along[fluid])
        exact = 0.1 * (-2.0 + (R + a - 2.0 * r) / r - profile / r**2)[fluid]  # nu (u'' + u' / r - u / r^2)
        error = ((acceleration * along[fluid]).sum(axis=1) - exact) / np.abs(exact).max()
        first.append(error[r[fluid] < a + d0].mean())
        ring = (s.kind == WALL) & (r < a) & (r > a - d0)
        ghost.append(((s.no_slip_velocity[ring] * along[ring]).sum(axis=1) - profile[ring]).mean()
                     / profile[fluid].max())
    ghost, first = np.array(ghost), np.array(first)
    assert np.all(np.log2(np.abs(ghost[:-1] / ghost[1:])) > 2.7), ghost
    assert np.all(np.abs(first) < [0.12, 0.06, 0.03]) and np.all(np.abs(first[:-1] / first[1:]) > 1.8), first


def test_startup_poiseuille_converges_at_second_order_with_mirror_walls():
    """Start-up Poiseuille at t = 0.0225 s, where the wall sets the error: 0.287, 0.072, 0.013 % of u_max at 10,
    20, 40 across (orders 2.0 and 2.5; eq. (35): 0.95, 0.034, 0.14 %, no order). The whole run's worst error
    (t = 0.0225, 0.1125 and 1 s) is 0.875 % at 20 across (eq. (35): 1.20 %), and stays near 0.9 % finer: at 1 s
    the error is the interior's, the Morris sum's lattice error at h = 1.5 d0 (0.26 %, the same without walls)
    and the drift of the quadratic equation of state's background pressure c^2 rho0 / 2 over sheared layers
    (0.6 %: 0.26 % in all with the linear equation of state)."""
    from csph.analysis.references import poiseuille_startup

    L, nu, F = 1e-3, 1e-6, 2e-4
    umax = F * L**2 / (8 * nu)
    errors = []
    for n in (10, 20, 40):
        sim = poiseuille(n, "mirror")
        sim.advance_to(0.0225)
        s = sim.state
        fluid = s.kind == FLUID
        y = s.position[fluid, 1]
        errors.append(np.abs(s.velocity[fluid, 0] - poiseuille_startup(y, 0.0225, L, nu, F)).max() / umax)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.5), (errors, orders)
    assert poiseuille_error(20, "wall_particles.treatment=mirror") < 0.0095


# ------------------------------------------------------------------------------------------------------------
# runs, restarts and refusals


def test_a_run_records_how_often_the_fit_falls_back(tmp_path):
    import subprocess
    import sys

    from csph.io.diagnostics import read_diagnostics

    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "csph", "run", str(CASES / "dam_break.yaml"), "--output", str(out),
                           "--set", "particles.spacing=0.01", "--set", "time.end=0.05",
                           "--set", "wall_particles.treatment=mirror", "--no-progress"],
                          capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    diag = read_diagnostics(out / "diagnostics.csv")
    linear, fallback = diag["mirror_linear_share"], diag["mirror_fallback_share"]
    assert np.all((linear >= 0) & (linear <= 1) & (fallback >= 0) & (fallback <= 1))
    # at rest most walls fit quadratically (the corners and the column's top edge less); then the column falls
    # onto the floor, and fluid moving onto a wall keeps eq. (35)'s values (measured: up to 56 % of the rows)
    assert fallback[0] < 0.25 and linear[0] < 0.25, (fallback, linear)
    assert fallback.max() > 2 * fallback[0] and linear.max() > 0.0, (fallback, linear)


def test_a_restart_with_mirror_walls_continues_bit_for_bit(tmp_path):
    from csph.engine.restore import restore_simulation
    from csph.io.checkpoint import read_checkpoint, write_checkpoint

    case = load_case(CASES / "dam_break.yaml", ["particles.spacing=0.01", "wall_particles.treatment=mirror"]).case
    straight = Simulation(case)
    straight.advance_to(0.02)
    path = tmp_path / "checkpoint.h5"
    write_checkpoint(path, straight, "name: x\n")
    straight.advance_to(0.03)
    restarted = restore_simulation(read_checkpoint(path), case)
    restarted.advance_to(0.03)
    assert np.array_equal(restarted.state.position, straight.state.position)
    assert np.array_equal(restarted.state.velocity, straight.state.velocity)


def test_an_stl_mould_mirrors_through_the_nearest_point_of_its_surface():
    """Every wall particle of the L-shaped mould has its mirror point on the fluid side, as far from the surface
    as the particle is (the nearest point of a facet, an edge or a vertex is the midpoint)."""
    from csph.scene.stl_columns import closest_surface_points

    case = load_case(CASES / "stl_mould.yaml", ["wall_particles.treatment=mirror", "particles.spacing=2e-3"]).case
    sim = Simulation(case)
    s = sim.state
    walls = s.kind == WALL
    x = s.position[walls]
    m = x + s.mirror_offset[walls]
    (mould,) = wall_geometries(case)
    region = Region(sim.scene.lower, sim.scene.upper, sim.scene.periodic)
    assert not mould.solid_side(m, 1e-9, region).any()
    surface = mould.surface
    midpoint = 0.5 * (x + m)
    again = closest_surface_points(midpoint, surface.vertices, surface.faces, 0.02)
    assert np.abs(again - midpoint).max() < 1e-12  # the midpoint lies on the surface
    assert np.linalg.norm(m - x, axis=1).min() > 0.4 * case.particles.spacing


def test_a_wall_type_without_mirror_points_is_a_case_error():
    from csph.scene.mirror import mirror_offsets

    class Unmirrored:
        type = "disc"

        def reflect(self, points, region):
            return None

        def describe(self):
            return "walls.0 (disc)"

    with pytest.raises(CaseError) as error:
        mirror_offsets([Unmirrored()], np.zeros(2, dtype=int), np.zeros((2, 2)), region_of(2), 0.01)
    assert "walls.0 (disc)" in str(error.value) and "wall_particles.treatment: paper" in str(error.value)


def test_startup_couette_under_the_sliding_block_with_mirror_walls():
    """The block wall sliding at U carries its particles' mirror offsets along (the case's default walls): worst
    error over the fluid at t = 0.05, 0.2 and 1 s, 0.50 % of U at 10 across and 0.19 % at 20 (measured; eq. (35):
    1.65 and 1.04 %). The error at t = 0.05 s, where the wall sets it, falls at order 1.4 (0.502, 0.187 %); the
    steady error (0.048, 0.051 % at t = 1 s) is the interior's, as in the resting channel."""
    from csph.analysis.references import couette_startup

    L, nu = 1e-3, 1e-6
    worst, early = {}, {}
    for across in (10, 20):
        d0 = L / across
        top = L + 4 * d0
        sim = sim_of("couette_moving_wall.yaml", f"particles.spacing={d0!r}", f"domain.max=[{12 * d0!r}, {top!r}]",
                     f"walls.1.max=[{12 * d0!r}, {top!r}]", f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]",
                     "wall_particles.treatment=mirror")
        speed = sim.case.walls[1].motion.velocity[0]
        worst[across] = 0.0
        for t in (0.05, 0.2, 1.0):
            sim.advance_to(t)
            s = sim.state
            fluid = s.kind == FLUID
            y = s.position[fluid, 1]
            exact = couette_startup(y, t, L, nu, speed)
            worst[across] = max(worst[across], np.abs(s.velocity[fluid, 0] - exact).max() / speed)
            early.setdefault(across, worst[across])
    assert worst[10] < 0.006 and worst[20] < 0.0025, worst
    assert np.log2(early[10] / early[20]) > 1.2, early


def test_a_block_mirrors_across_its_nearest_face_but_not_along_a_periodic_axis_it_spans():
    case = load_case(CASES / "couette_moving_wall.yaml").case
    block = wall_geometries(case)[1]
    lo, hi = np.asarray(block.spec.min), np.asarray(block.spec.max)
    region = Region(np.asarray(case.domain.min, float), np.asarray(case.domain.max, float),
                    np.asarray(case.domain.periodic))
    # the plate spans the periodic x axis: a particle by its x end still mirrors across the face below
    point = np.array([[lo[0] + 1e-6, lo[1] + 3e-5]])
    assert np.allclose(block.reflect(point, region), [[lo[0] + 1e-6, lo[1] - 3e-5]])
    assert hi[1] > lo[1]


def test_a_free_slip_wall_holds_no_shear():
    """No slip at y = 0, free slip at y = L: the steady profile u = F y (2 L - y) / (2 nu), whose slope vanishes
    at the free-slip wall, is balanced in every row, the last one under the free-slip wall included, to the
    interior's lattice error (0.26 % of F); its velocity there is the fluid's own, not zero."""
    L, nu, F = 1e-3, 1e-6, 2e-4
    sim = poiseuille(20, "mirror", "walls.1.slip=free_slip")
    s = sim.state
    fluid = s.kind == FLUID
    y = s.position[fluid, 1]
    s.velocity[fluid, 0] = F / (2 * nu) * y * (2 * L - y)
    sim.system.evaluate()
    a = s.acceleration[fluid, 0] / F
    row = np.round(y * 20 / L - 0.5).astype(int)
    by_row = np.array([a[row == r].mean() for r in range(20)])
    assert np.abs(by_row - by_row[10]).max() < 1e-3 and abs(by_row[10]) < 0.005, by_row


def test_free_slip_needs_mirror_walls():
    import yaml

    from tests.helpers import case_errors

    data = yaml.safe_load((CASES / "poiseuille_newtonian.yaml").read_text())
    errors = case_errors(data, ["walls.1.slip=free_slip"])
    assert any("walls.1.slip" in e and "wall_particles.treatment: mirror" in e for e in errors), errors
