"""Numba pair loops against the all-pairs numpy references, on jittered particle sets."""

import numpy as np
import pytest

from csph.physics.kernels import kernel_factor, kernel_value
from csph.sph import passes
from csph.sph.neighbours import NeighbourList
from tests import reference as ref
from tests.helpers import particle_set

CASES = [(2, False), (2, True), (3, False), (3, True)]


def nojit_2d(variants):
    """The variants with their 2D ones marked nojit: those run in about a second without the JIT."""
    marked = []
    for v in variants:
        values = v if isinstance(v, tuple) else (v,)
        marked.append(pytest.param(*values, marks=pytest.mark.nojit) if values[0] == 2 else v)
    return marked


@pytest.mark.nojit
@pytest.mark.parametrize("dim,periodic", CASES)
def test_neighbour_list_matches_all_pairs(dim, periodic):
    s = particle_set(dim, periodic)
    _, r = ref.pairs(s["position"], s["box"], s["per"])
    nl = s["nl"]
    radius = nl.support + nl.skin
    for i in range(len(s["kind"])):
        got = sorted(nl.index[nl.start[i]:nl.start[i + 1]].tolist())
        want = sorted(j for j in np.where(r[i] < radius)[0] if j != i)
        assert got == want


def _moved(s, velocity_gradient, translation, noise, seed):
    """The set moved by an affine field (translation + velocity_gradient . x) plus random noise; walls stay
    put, as they do in the engine."""
    rng = np.random.default_rng(seed)
    x = s["position"]
    moved = x + translation + x @ np.asarray(velocity_gradient).T + noise * rng.normal(size=x.shape)
    walls = s["kind"] == 1
    moved[walls] = x[walls]
    for d in range(x.shape[1]):
        if s["per"][d]:
            moved[:, d] %= s["box"][d]
    return moved


def _missing_pairs(s, moved):
    """Pairs now within the support that the list (built before the move) does not hold."""
    nl = s["nl"]
    _, r = ref.pairs(moved, s["box"], s["per"])
    listed = np.zeros(r.shape, bool)
    for i in range(len(r)):
        listed[i, nl.index[nl.start[i]:nl.start[i + 1]]] = True
    near = (r < nl.support) & ~np.eye(len(r), dtype=bool)
    return int(np.count_nonzero(near & ~listed))


@pytest.mark.parametrize("walls", [False, True], ids=["fluid-only", "walls"])
def test_relative_motion_test_never_keeps_a_list_that_misses_a_pair(walls):
    """200 random motions of the fluid (translations of up to 20 supports without walls, up to half a
    support past walls that stay put; strains; noise) in 2D and 3D, periodic and not: no list kept by
    needs_rebuild misses a pair within the support, and enough are kept for that to mean something
    (rules weakened to same-cell pairs, or blind to the walls' cells, fail here)."""
    rng = np.random.default_rng(1)
    kept = 0
    for k in range(200):
        dim, periodic = CASES[k % 4]
        s = particle_set(dim, periodic, seed=k % 7)
        nl = s["nl"]
        nl.relative = True
        if not walls:
            s["kind"][:] = 0
            nl.build(s["position"], s["kind"], len(s["kind"]))
        gradient = rng.uniform(0, 0.1) * rng.uniform(-1, 1, (dim, dim))
        shift = rng.uniform(0, 0.05) if walls else rng.uniform(0, 2.0)
        moved = _moved(s, gradient, shift * rng.uniform(-1, 1, dim), rng.uniform(0, 0.005), k)
        if not nl.needs_rebuild(moved, len(moved)):
            kept += 1
            assert _missing_pairs(s, moved) == 0, (k, dim, periodic)
    assert kept >= 8, kept


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_relative_motion_test_keeps_the_list_under_a_translation_and_not_under_a_shear(dim, periodic):
    s = particle_set(dim, periodic)
    nl = s["nl"]
    n = len(s["kind"])
    # fluid sliding past a wall that stays put: the relative motion test must see the wall
    slid = _moved(s, np.zeros((dim, dim)), np.eye(dim)[0] * 2.0 * nl.skin, 0.0, 0)
    nl.relative = True
    assert nl.needs_rebuild(slid, n)
    s["kind"][:] = 0  # no walls from here on
    nl.build(s["position"], s["kind"], n)
    translation = np.full(dim, 0.7 * nl.support)  # 14 half skins
    moved = _moved(s, np.zeros((dim, dim)), translation, 0.0, 0)
    nl.relative = False
    assert nl.needs_rebuild(moved, n)  # the Verlet test alone rebuilds
    nl.relative = True
    assert not nl.needs_rebuild(moved, n)
    assert _missing_pairs(s, moved) == 0
    # a shear that moves neighbours a skin apart: the list must go
    gradient = np.zeros((dim, dim))
    gradient[0, 1] = 3.0 * nl.skin / nl.support
    sheared = _moved(s, gradient, np.zeros(dim), 0.0, 0)
    assert nl.needs_rebuild(sheared, n)
    # with halo rows (the last 5 rows, not owned) only the Verlet test applies
    nl.build(s["position"], s["kind"], n - 5)
    assert nl.needs_rebuild(moved, n - 5)


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_wall_extrapolation(dim, periodic):
    s = particle_set(dim, periodic)
    g = np.zeros(dim)
    g[-1] = -9.81
    for hydro in (False, True):
        p = s["pressure"].copy()
        ghost = np.zeros_like(s["velocity"])
        passes.wall_extrapolation(s["position"], s["velocity"], p, s["density"], s["kind"], s["nl"].start,
                                  s["nl"].index, len(p), s["h"], s["box"], s["per"], 7.0, g, hydro, ghost)
        p_ref, ghost_ref = ref.wall_extrapolation(s["position"], s["velocity"], s["pressure"], s["density"],
                                                  s["kind"], s["h"], s["box"], s["per"], 7.0, g, hydro)
        np.testing.assert_allclose(p, p_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ghost, ghost_ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_density_gradient(dim, periodic):
    s = particle_set(dim, periodic)
    out = np.zeros_like(s["position"])
    passes.density_gradient(s["position"], s["density"], s["mass"], s["kind"], s["nl"].start, s["nl"].index,
                            len(s["kind"]), s["h"], s["box"], s["per"], out)
    want = ref.density_gradient(s["position"], s["density"], s["mass"], s["kind"], s["h"], s["box"], s["per"])
    np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


@pytest.mark.nojit
def test_density_gradient_exact_for_linear_field():
    s = particle_set(3, False)
    slope = np.array([3.0, -2.0, 5.0])
    density = 1000 + s["position"] @ slope
    out = np.zeros_like(s["position"])
    passes.density_gradient(s["position"], density, s["mass"], s["kind"], s["nl"].start, s["nl"].index,
                            len(density), s["h"], s["box"], s["per"], out)
    np.testing.assert_allclose(out[s["kind"] == 0], np.broadcast_to(slope, out[s["kind"] == 0].shape), rtol=1e-9)


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
@pytest.mark.parametrize("diffusion", [0, 1, 2])
def test_velocity_gradient_and_density_rate(dim, periodic, diffusion):
    s = particle_set(dim, periodic)
    n = len(s["kind"])
    rng = np.random.default_rng(1)
    ghost = rng.normal(size=s["velocity"].shape) * (s["kind"] == 1)[:, None]
    dgrad = rng.normal(size=s["position"].shape) if diffusion == 2 else np.zeros((0, dim))
    L = np.zeros((n, dim * dim))
    drho = np.zeros(n)
    passes.velocity_gradient_and_density_rate(s["position"], s["velocity"], ghost, s["density"], s["mass"],
                                              s["kind"], s["nl"].start, s["nl"].index, n, s["h"], s["box"],
                                              s["per"], diffusion, 0.1, 30.0, dgrad, True, np.zeros((0, dim * dim)),
                                              np.zeros(0, bool), L, drho)
    L_ref, drho_ref = ref.velocity_gradient_and_density_rate(
        s["position"], s["velocity"], ghost, s["density"], s["mass"], s["kind"], s["h"], s["box"], s["per"],
        diffusion, 0.1, 30.0, dgrad if diffusion == 2 else None)
    np.testing.assert_allclose(L, L_ref, rtol=1e-9, atol=1e-9 * np.abs(L_ref).max())
    np.testing.assert_allclose(drho, drho_ref, rtol=1e-9, atol=1e-9 * np.abs(drho_ref).max())


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
@pytest.mark.parametrize("laplacian", [0.0, 0.5])
def test_momentum_rate(dim, periodic, laplacian):
    s = particle_set(dim, periodic)
    n = len(s["kind"])
    rng = np.random.default_rng(2)
    ghost = rng.normal(size=s["velocity"].shape) * (s["kind"] == 1)[:, None]
    nsym = 3 if dim == 2 else 6
    stress = rng.normal(size=(n, nsym)) * 10
    full = np.zeros((n, dim, dim))
    for a in range(dim):
        for b in range(dim):
            full[:, a, b] = stress[:, passes.sym_index(dim, a, b)]
    body = np.arange(1.0, dim + 1)
    acc = np.zeros((n, dim))
    passes.momentum_rate(s["position"], s["velocity"], ghost, s["density"], s["pressure"], stress, s["mass"],
                         s["kind"], s["nl"].start, s["nl"].index, n, s["h"], s["box"], s["per"], 30.0, 0.1, 1.0,
                         0.5, laplacian, body, np.zeros((0, dim * dim)), np.zeros(0, bool), acc)
    want = ref.momentum_rate(s["position"], s["velocity"], ghost, s["density"], s["pressure"], full, s["mass"],
                             s["kind"], s["h"], s["box"], s["per"], 30.0, 0.1, 1.0, 0.5, laplacian, body)
    np.testing.assert_allclose(acc, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


@pytest.mark.nojit
@pytest.mark.parametrize("dim", [2, 3])
def test_kernel_normalisation(dim):
    """The Wendland quintic integrates to one over its support (midpoint rule on a fine grid)."""
    h = 1.0
    n = 400 if dim == 2 else 120
    x = (np.arange(n) + 0.5) / n * 4 - 2
    grids = np.meshgrid(*[x] * dim, indexing="ij")
    r = np.sqrt(sum(g**2 for g in grids))
    w0 = kernel_factor(dim, h)
    total = np.vectorize(lambda rr: kernel_value(rr, h, w0))(r.ravel()).sum() * (4 / n) ** dim
    assert abs(total - 1) < 2e-3 if dim == 3 else abs(total - 1) < 2e-4
    # and the analytic radial integral, independently of any grid
    from scipy.integrate import quad

    area = 2 * np.pi if dim == 2 else 4 * np.pi
    radial, _ = quad(lambda rr: kernel_value(rr, h, w0) * area * rr ** (dim - 1), 0, 2)
    assert abs(radial - 1) < 1e-12


@pytest.mark.nojit
def test_morris_sum_of_a_parabola_on_the_square_lattice_is_weak_at_small_smoothing_lengths():
    """Morris's viscous sum 2 sum_j V_j F(r_ij) (u_i - u_j) of u = y^2 / 2 on the unit square lattice, whose
    Laplacian is 1: the lattice sum falls short by 2.6 % at h = 1.3 d0, 0.26 % at 1.5 and 0.08 % at 2 (the
    continuous integral is exact for any h). Viscous flows on a lattice at h = 1.3 d0 see a viscosity that
    much too low: the cylinder array's Darcy velocity 2 % high (cases/cylinder_array.yaml)."""
    from csph.physics.kernels import kernel_gradient_factor

    steps = np.arange(-4, 5, dtype=float)
    x, y = (a.ravel() for a in np.meshgrid(steps, steps))
    r = np.hypot(x, y)
    shortfall = {}
    for ratio in (1.3, 1.5, 2.0):
        w0 = kernel_factor(2, ratio)
        factor = np.array([kernel_gradient_factor(rr, ratio, w0) for rr in r])
        shortfall[ratio] = 1.0 + (factor * y * y).sum()  # the sum gives -sum F y^2 at the origin
    assert shortfall[1.3] == pytest.approx(0.0261, abs=5e-4)
    assert shortfall[1.5] == pytest.approx(0.0026, abs=5e-5)
    assert shortfall[2.0] == pytest.approx(0.0008, abs=5e-5)


# (dim, periodic, diffusion form, artificial viscosity, Laplacian viscosity): the variants the shipped
# cases compile, plus the inviscid and diffusion-free ones
FUSED_VARIANTS = [
    (2, True, 1, True, True),
    (2, False, 2, True, True),
    (3, False, 1, True, True),
    (3, True, 2, False, True),
    (2, False, 0, True, False),
]


@pytest.mark.parametrize("dim,periodic,diffusion,av,laplacian", nojit_2d(FUSED_VARIANTS))
def test_fused_fluid_rates(dim, periodic, diffusion, av, laplacian):
    """The fused Newtonian loop gives the density rate and acceleration of the separate references."""
    from csph.sph.loop_options import VISCOSITY_MORRIS, VISCOSITY_NONE, LoopOptions
    from csph.sph.pair_rates import (KernelSupport, NeighbourRows, PairFields, PairParameters, PairRates,
                                     fused_rates_kernel)

    s = particle_set(dim, periodic)
    n = len(s["kind"])
    rng = np.random.default_rng(3)
    # fluid rows of the no-slip velocity are the fluid's own velocity (as wall_extrapolation writes them)
    ghost = rng.normal(size=s["velocity"].shape) * (s["kind"] == 1)[:, None]
    no_slip = np.where((s["kind"] == 1)[:, None], ghost, s["velocity"])
    dgrad = rng.normal(size=s["position"].shape) if diffusion == 2 else np.zeros((0, dim))
    eta = 0.5 if laplacian else 0.0
    chi = 0.1 if av else 0.0
    body = np.arange(1.0, dim + 1)
    per = s["per"]
    extent = np.full(dim, 0.9)  # n_side * d0 of particle_set
    period = np.where(per, extent, 0.0)
    inverse = np.where(per, 1 / extent, 0.0)
    drho = np.zeros(n)
    acc = np.zeros((n, dim))
    kernel = fused_rates_kernel(LoopOptions(dim, periodic, False, diffusion, av,
                                            VISCOSITY_MORRIS if laplacian else VISCOSITY_NONE))
    kernel(PairFields(s["position"], s["velocity"], no_slip, s["density"], s["pressure"], s["mass"], s["kind"], dgrad,
                      np.zeros((0, 0)), np.zeros((0, dim * dim)), np.zeros((0, dim * dim)), np.zeros(0, bool)),
           NeighbourRows(s["nl"].start, s["nl"].index, n), KernelSupport(s["h"], period, inverse),
           PairParameters(0.1, 30.0, chi, 1.0, 0.5, eta, body),
           PairRates(drho, acc, np.zeros((0, dim * dim))))
    _, drho_ref = ref.velocity_gradient_and_density_rate(
        s["position"], s["velocity"], ghost, s["density"], s["mass"], s["kind"], s["h"], s["box"], per,
        diffusion, 0.1, 30.0, dgrad if diffusion == 2 else None)
    acc_ref = ref.momentum_rate(s["position"], s["velocity"], ghost, s["density"], s["pressure"],
                                np.zeros((n, dim, dim)), s["mass"], s["kind"], s["h"], s["box"], per, 30.0, chi,
                                1.0, 0.5, eta, body)
    fluid = s["kind"] == 0
    np.testing.assert_allclose(drho, drho_ref, rtol=1e-9, atol=1e-9 * np.abs(drho_ref).max())
    np.testing.assert_allclose(acc[fluid], acc_ref[fluid], rtol=1e-9, atol=1e-9 * np.abs(acc_ref).max())
    assert np.all(acc[~fluid] == 0) and np.all(drho[~fluid] == 0)


@pytest.mark.parametrize("dim", nojit_2d([2, 3]))
def test_neighbour_list_holds_reserve_particles_but_not_their_outside_count(dim):
    """Inlet reserves are neighbours of the fluid like the rest (the reservoir supports the fluid at the
    exit); their own rows list only their fluid neighbours (their pressure comes from the fluid); and a
    reserve upstream of the grid does not count as a particle that left the region."""
    s = particle_set(dim, False)
    kind = s["kind"].copy()
    kind[::7] = 2
    nl = s["nl"]
    nl.build(s["position"], kind, len(kind))
    _, r = ref.pairs(s["position"], s["box"], s["per"])
    radius = nl.support + nl.skin
    for i in range(len(kind)):
        got = sorted(nl.index[nl.start[i]:nl.start[i + 1]].tolist())
        near = [j for j in np.where(r[i] < radius)[0] if j != i]
        assert got == sorted(near if kind[i] != 2 else [j for j in near if kind[j] == 0])
    assert np.any(kind[nl.index[nl.start[0]:nl.start[-1]]] == 2)  # fluid rows do list reserves
    position = s["position"].copy()
    position[0] = nl.grid.upper + 1.0  # a reserve (index 0) outside the grid
    nl.build(position, kind, len(kind))
    assert nl.outside == 0
    position[1] = nl.grid.upper + 1.0  # a fluid or wall particle outside it
    nl.build(position, kind, len(kind))
    assert nl.outside == 1


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_boundary_rows_may_list_only_their_fluid_neighbours(dim, periodic):
    """With boundary_fluid_only, wall and reserve rows hold exactly their fluid neighbours, fluid rows all of
    theirs, and the walls' pressure and ghost velocity (the only pass that reads wall rows) are unchanged."""
    from csph.sph.groups import KernelSupport, NeighbourRows
    from csph.sph.loop_options import LoopOptions
    from csph.sph.wall_values import WallFields, WallParameters, WallValues, wall_values_kernel

    s = particle_set(dim, periodic)
    kind = s["kind"].copy()
    kind[::11] = 2
    n = len(kind)
    full = s["nl"]
    full.build(s["position"], kind, n)
    pruned = NeighbourList(full.grid, full.support, full.skin, boundary_fluid_only=True)
    pruned.build(s["position"], kind, n)
    _, r = ref.pairs(s["position"], s["box"], s["per"])
    radius = full.support + full.skin
    for i in range(n):
        near = [j for j in np.where(r[i] < radius)[0] if j != i]
        want = near if kind[i] == 0 else [j for j in near if kind[j] == 0]
        assert sorted(pruned.index[pruned.start[i]:pruned.start[i + 1]].tolist()) == sorted(want)
    assert pruned.pairs < full.pairs
    kernel = wall_values_kernel(LoopOptions(dim, periodic))
    out = []
    for nl in (full, pruned):
        pressure = s["pressure"].copy()
        ghost = np.zeros_like(s["velocity"])
        kernel(WallFields(s["position"], s["velocity"], s["density"], kind), NeighbourRows(nl.start, nl.index, n),
               KernelSupport(s["h"], full.grid.period, full.grid.inverse_period),
               WallParameters(0.0, np.zeros(dim), True), WallValues(pressure, ghost, np.zeros((0, 0, 0))))
        out.append((pressure, ghost))
    np.testing.assert_allclose(out[1][0], out[0][0], rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(out[1][1], out[0][1], rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_wall_rows_far_from_the_fluid_are_empty_and_near_walls_keep_their_gradient(dim, periodic):
    """The full list (the stress form's, which reads the walls' velocity gradient): a wall row holds every
    neighbour where some fluid lies within the search radius and nothing elsewhere, and the walls' velocity
    gradient, where fluid reads it, is that of the complete list."""
    from csph.sph.loop_options import VISCOSITY_STRESS, LoopOptions
    from csph.sph.pair_rates import (KernelSupport, NeighbourRows, PairFields, PairParameters, PairRates,
                                     gradient_pass_kernel)

    s = particle_set(dim, periodic)
    position = s["position"]
    kind = s["kind"].copy()
    kind[position[:, -1] < 0.6] = 1  # a wall six layers thick: its bottom layers are far from the fluid
    n = len(kind)
    nl = s["nl"]
    nl.build(position, kind, n)
    _, r = ref.pairs(position, s["box"], s["per"])
    radius = nl.support + nl.skin
    empty = 0
    complete_start = np.zeros(n + 1, dtype=np.int64)
    complete = []
    for i in range(n):
        near = [j for j in np.where(r[i] < radius)[0] if j != i]
        wet = any(kind[j] == 0 for j in near)
        got = sorted(nl.index[nl.start[i]:nl.start[i + 1]].tolist())
        assert got == (sorted(near) if kind[i] == 0 or wet else [])
        empty += kind[i] == 1 and not wet
        complete += near
        complete_start[i + 1] = len(complete)
    assert empty > 0
    kernel = gradient_pass_kernel(LoopOptions(dim, periodic, viscosity=VISCOSITY_STRESS))
    out = []
    for start, index in ((nl.start, nl.index), (complete_start, np.array(complete, dtype=np.int32))):
        gradient = np.zeros((n, dim * dim))
        kernel(PairFields(position, s["velocity"], s["velocity"], s["density"], np.zeros(0), s["mass"], kind,
                          np.zeros((0, dim)), np.zeros((0, 0)), gradient, np.zeros((0, dim * dim)),
                          np.zeros(0, dtype=np.bool_)),
               NeighbourRows(start, index, n), KernelSupport(s["h"], nl.grid.period, nl.grid.inverse_period),
               PairParameters(0.0, 30.0, 0.0, 0.0, 0.0, 0.0, np.zeros(dim)),
               PairRates(np.zeros(n), np.zeros((0, dim)), gradient))
        out.append(gradient)
    read = np.zeros(n, dtype=bool)  # rows some fluid particle reads: fluid, and walls in a fluid's support
    for i in np.where(kind == 0)[0]:
        read[i] = True
        read[np.where(r[i] < 2 * s["h"])[0]] = True
    assert np.any(read & (kind == 1))
    np.testing.assert_allclose(out[0][read], out[1][read], rtol=1e-12, atol=1e-12 * np.abs(out[1]).max())
    # the sort before a build puts walls with no fluid in the cells around theirs last: only walls with no
    # fluid within the radius (so with empty rows), and all rows once
    order = nl.spatial_order(position, kind, n)
    assert sorted(order.tolist()) == list(range(n))
    dry = np.array([kind[i] == 1 and not np.any((r[i] < radius) & (kind == 0)) for i in range(n)])
    head = len(order)
    while head > 0 and dry[order[head - 1]]:
        head -= 1
    assert np.all(dry[order[head:]])
    if not periodic:
        assert head < n  # the wall's bottom layer has no fluid in the cells around it
    nl.build(position[order], kind[order], n)
    assert nl.active_rows <= head


@pytest.mark.nojit
def test_spatial_order_sorts_by_cell_and_keeps_every_particle():
    s = particle_set(3, True)
    kind = s["kind"].copy()
    kind[5] = 2
    nl = s["nl"]
    order = nl.spatial_order(s["position"], kind, len(kind))
    assert sorted(order.tolist()) == list(range(len(kind)))
    g = nl.grid
    cell = np.floor((s["position"][order] - g.lower) / g.cell_size).astype(int) % g.n_cells
    linear = cell[:, 0] + g.n_cells[0] * (cell[:, 1] + g.n_cells[1] * cell[:, 2])
    assert np.all(np.diff(linear) >= 0)


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_shifting_displacement(dim, periodic):
    from csph.sph.groups import KernelSupport, NeighbourRows, Particles
    from csph.sph.shifting import ShiftingParameters, shifting_displacement

    s = particle_set(dim, periodic)
    n = len(s["kind"])
    extent = np.full(dim, 0.9)
    period = np.where(s["per"], extent, 0.0)
    inverse = np.where(s["per"], 1 / extent, 0.0)
    d0 = 0.1
    # the cap binds for some particles and not for others; with free_surface: none (surface divergence -inf)
    # the particles the test leaves out at the set's edges are shifted too
    for max_shift, detect in ((1.0, True), (0.002, True), (1.0, False)):
        shift = np.zeros((n, dim))
        shifting_displacement(Particles(s["position"], s["density"], s["mass"], s["kind"]),
                              NeighbourRows(s["nl"].start, s["nl"].index, n), KernelSupport(s["h"], period, inverse),
                              ShiftingParameters(d0, 1e-3, 0.2, max_shift, dim - 0.5 if detect else -np.inf), shift)
        want = ref.shifting_displacement(s["position"], s["density"], s["mass"], s["kind"], s["h"], d0, s["box"],
                                         s["per"], 1e-3, 0.2, max_shift, detect)
        unshifted = np.all(want == 0, axis=1) & (s["kind"] == 0)
        assert np.abs(want).max() > 0 and (np.any(unshifted) if detect else not np.any(unshifted))
        np.testing.assert_allclose(shift, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_shift_correction_carries_linear_fields_to_the_new_positions(dim, periodic):
    """Velocity, density and polymer stress that are linear in space take their values at the shifted
    positions (to round-off), next to the walls too, where the fluid-only support is cut; without the
    correction they are off by |delta_r| |grad phi|."""
    from csph.sph.groups import KernelSupport, NeighbourRows, Particles
    from csph.sph.shifting import CarriedFields, FieldIncrements, apply_field_increments, shifted_field_increments

    s = particle_set(dim, periodic)
    n = len(s["kind"])
    extent = np.full(dim, 0.9)
    period = np.where(s["per"], extent, 0.0)
    inverse = np.where(s["per"], 1 / extent, 0.0)
    rng = np.random.default_rng(7)
    fluid = s["kind"] == 0
    # linear fields; along a periodic axis a linear field cannot be periodic, so there they vary only
    # across it
    axes = np.where(s["per"], 0.0, 1.0)
    x = s["position"]
    u_slope = rng.normal(size=(dim, dim)) * axes
    rho_slope = rng.normal(size=dim) * axes * 50
    comps = 4 if dim == 2 else 6  # xx, yy, xy, zz in 2D
    tau_slope = rng.normal(size=(2, comps, dim)) * axes * 10
    velocity = x @ u_slope.T
    density = 1000 + x @ rho_slope
    polymer = np.einsum("mcd,nd->nmc", tau_slope, x)
    # shifted: the particles whose support is cut only by the walls below (those at the set's outer faces,
    # a free surface, are never shifted)
    inner = np.all((x > 2 * s["h"]) & (x < 0.9 - 2 * s["h"]) | s["per"], axis=1)
    inner |= fluid & np.all((x > 2 * s["h"]) & (x < 0.9 - 2 * s["h"]) | s["per"] | (np.arange(dim) == dim - 1),
                            axis=1) & (x[:, -1] < 0.5)
    shift = rng.uniform(-0.01, 0.01, size=(n, dim)) * (fluid & inner)[:, None]
    shift[np.flatnonzero(fluid)[::5]] = 0.0  # unshifted particles keep their values
    du, drho, dtau = np.zeros_like(velocity), np.zeros(n), np.zeros_like(polymer)
    shifted_field_increments(Particles(x, density, s["mass"], s["kind"]),
                             NeighbourRows(s["nl"].start, s["nl"].index, n), KernelSupport(s["h"], period, inverse),
                             CarriedFields(shift, velocity, polymer), FieldIncrements(du, drho, dtau))
    before = velocity.copy()
    apply_field_increments(velocity, density, polymer, du, drho, dtau, n, np.zeros(0))
    moved = x + shift
    near_wall = fluid & inner & (x[:, -1] < 0.2 + 2 * s["h"])
    assert near_wall.sum() >= 8
    np.testing.assert_allclose(velocity[fluid], (moved @ u_slope.T)[fluid], atol=1e-12)
    np.testing.assert_allclose(density[fluid], (1000 + moved @ rho_slope)[fluid], rtol=1e-14)
    np.testing.assert_allclose(polymer[fluid], np.einsum("mcd,nd->nmc", tau_slope, moved)[fluid], atol=1e-12)
    assert np.abs(before[near_wall] - (moved @ u_slope.T)[near_wall]).max() > 1e-3  # what the correction removed
    np.testing.assert_array_equal(du[~fluid], 0.0)


@pytest.mark.parametrize("dim", nojit_2d([2, 3]))
def test_shift_correction_of_the_direct_stress_keeps_the_conformation_positive(dim):
    """Where tau + increment would leave I + tau/G0 outside the positive-definite cone, that mode keeps its
    value; the other mode, and velocity and density, take their increments."""
    from csph.sph.shifting import apply_field_increments

    comps = 4 if dim == 2 else 6
    g0 = np.array([2.0, 5.0])
    tau = np.zeros((1, 2, comps))
    tau[0, :, 0] = [-1.9, 1.0]  # mode 0: c_xx = 0.05, nearly singular
    dtau = np.zeros_like(tau)
    dtau[0, :, 0] = -0.2  # would make mode 0's c_xx = -0.05; mode 1's stays 1.16
    velocity, density = np.zeros((1, dim)), np.array([1000.0])
    apply_field_increments(velocity, density, tau, np.ones((1, dim)), np.array([0.5]), dtau, 1, g0)
    np.testing.assert_array_equal(tau[0, :, 0], [-1.9, 0.8])
    np.testing.assert_array_equal(velocity, 1.0)
    assert density[0] == 1000.5
    # psi = log(I + tau/G0) (no moduli): any symmetric tensor, so every increment is taken
    apply_field_increments(velocity, density, tau, np.ones((1, dim)), np.array([0.5]), dtau, 1, np.zeros(0))
    np.testing.assert_allclose(tau[0, :, 0], [-2.1, 0.6])


# --- kernel-gradient correction (paper eq. 24) and CSPH (28) -----------------------------------

def corrections(s, mode, completeness=0.95, conditioning=0.0, walls_are_boundary=True):
    from csph.sph.correction import CorrectionParameters, correction_matrices
    from csph.sph.groups import KernelSupport, NeighbourRows, Particles

    n, dim = s["position"].shape
    extent = np.full(dim, 0.9)
    period = np.where(s["per"], extent, 0.0)
    inverse = np.where(s["per"], 1 / extent, 0.0)
    correction = np.zeros((n, dim * dim))
    corrected = np.zeros(n, bool)
    correction_matrices(Particles(s["position"], s["density"], s["mass"], s["kind"]),
                        NeighbourRows(s["nl"].start, s["nl"].index, n), KernelSupport(s["h"], period, inverse),
                        CorrectionParameters(mode, completeness, conditioning, walls_are_boundary), correction,
                        corrected)
    return correction, corrected


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_correction_matrices_and_the_csph_criterion(dim, periodic):
    from csph.sph.correction import GRADIENT_CSPH, GRADIENT_KGC

    s = particle_set(dim, periodic)
    inv, shepard, wall_near = ref.correction_matrices(s["position"], s["density"], s["mass"], s["kind"], s["h"],
                                                      s["box"], s["per"])
    fluid = s["kind"] == 0
    correction, corrected = corrections(s, GRADIENT_KGC)
    assert np.array_equal(corrected, fluid)
    np.testing.assert_allclose(correction[fluid].reshape(-1, dim, dim), inv[fluid], rtol=1e-9,
                               atol=1e-9 * np.abs(inv).max())
    _, interior = corrections(s, GRADIENT_CSPH)
    assert np.array_equal(interior, fluid & (shepard >= 0.95) & ~wall_near)
    assert 0 < interior.sum() < fluid.sum()  # the set has a free top surface and a wall below
    _, interior_walls_ok = corrections(s, GRADIENT_CSPH, walls_are_boundary=False)
    assert np.array_equal(interior_walls_ok, fluid & (shepard >= 0.95))


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_correction_loop_with_the_density_gradient_gives_both(dim, periodic):
    """The fused loop of a corrected run with delta-SPH: the same matrices and branch flags as the plain
    correction loop, and the density gradient of the separate pass (itself checked against the reference)."""
    from csph.sph.correction import GRADIENT_CSPH, CorrectionMatrices, CorrectionParameters, correction_kernel
    from csph.sph.groups import KernelSupport, NeighbourRows, Particles
    from csph.sph.loop_options import DIFFUSION_DELTA, LoopOptions

    s = particle_set(dim, periodic)
    n = len(s["kind"])
    extent = np.full(dim, 0.9)
    period = np.where(s["per"], extent, 0.0)
    inverse = np.where(s["per"], 1 / extent, 0.0)
    density = s["density"] * (1 + 0.01 * np.sin(7 * s["position"][:, 0]))  # a density that varies
    want_correction, want_corrected = corrections(dict(s, density=density), GRADIENT_CSPH)
    want_gradient = np.zeros_like(s["position"])
    passes.density_gradient(s["position"], density, s["mass"], s["kind"], s["nl"].start, s["nl"].index, n, s["h"],
                            s["box"], s["per"], want_gradient)
    correction = np.zeros((n, dim * dim))
    corrected = np.zeros(n, bool)
    gradient = np.full_like(s["position"], np.nan)
    fused = correction_kernel(LoopOptions(dim, bool(np.any(s["per"])), True, DIFFUSION_DELTA))
    fused(Particles(s["position"], density, s["mass"], s["kind"]), NeighbourRows(s["nl"].start, s["nl"].index, n),
          KernelSupport(s["h"], period, inverse), CorrectionParameters(GRADIENT_CSPH, 0.95, 0.0, True),
          CorrectionMatrices(correction, corrected, gradient))
    assert np.array_equal(corrected, want_corrected)
    np.testing.assert_allclose(correction, want_correction, rtol=1e-12, atol=1e-12 * np.abs(want_correction).max())
    assert np.abs(want_gradient).max() > 0
    np.testing.assert_allclose(gradient, want_gradient, rtol=1e-10, atol=1e-10 * np.abs(want_gradient).max())


@pytest.mark.parametrize("dim,periodic", nojit_2d(CASES))
def test_corrected_passes_match_the_references(dim, periodic):
    from csph.sph.correction import GRADIENT_CSPH

    s = particle_set(dim, periodic)
    n = len(s["kind"])
    correction, corrected = corrections(s, GRADIENT_CSPH, walls_are_boundary=False)
    rng = np.random.default_rng(7)
    ghost = rng.normal(size=s["velocity"].shape) * (s["kind"] == 1)[:, None]
    L = np.zeros((n, dim * dim))
    drho = np.zeros(n)
    passes.velocity_gradient_and_density_rate(s["position"], s["velocity"], ghost, s["density"], s["mass"],
                                              s["kind"], s["nl"].start, s["nl"].index, n, s["h"], s["box"],
                                              s["per"], 1, 0.1, 30.0, np.zeros((0, dim)), True, correction,
                                              corrected, L, drho)
    A = correction.reshape(n, dim, dim)
    L_ref, drho_ref = ref.velocity_gradient_and_density_rate(
        s["position"], s["velocity"], ghost, s["density"], s["mass"], s["kind"], s["h"], s["box"], s["per"],
        1, 0.1, 30.0, None, A, corrected)
    np.testing.assert_allclose(L, L_ref, rtol=1e-9, atol=1e-9 * np.abs(L_ref).max())
    np.testing.assert_allclose(drho, drho_ref, rtol=1e-9, atol=1e-9 * np.abs(drho_ref).max())
    nsym = 3 if dim == 2 else 6
    stress = rng.normal(size=(n, nsym)) * 10
    full = np.zeros((n, dim, dim))
    for a in range(dim):
        for b in range(dim):
            full[:, a, b] = stress[:, passes.sym_index(dim, a, b)]
    acc = np.zeros((n, dim))
    body = np.arange(1.0, dim + 1)
    passes.momentum_rate(s["position"], s["velocity"], ghost, s["density"], s["pressure"], stress, s["mass"],
                         s["kind"], s["nl"].start, s["nl"].index, n, s["h"], s["box"], s["per"], 30.0, 0.1, 1.0,
                         0.5, 0.5, body, correction, corrected, acc)
    want = ref.momentum_rate(s["position"], s["velocity"], ghost, s["density"], s["pressure"], full, s["mass"],
                             s["kind"], s["h"], s["box"], s["per"], 30.0, 0.1, 1.0, 0.5, 0.5, body, A, corrected)
    np.testing.assert_allclose(acc, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


@pytest.mark.parametrize("dim", nojit_2d([2, 3]))
def test_kgc_gradient_of_a_linear_field_is_exact_where_tsph_is_not(dim):
    """On a jittered set with a free surface, KGC reproduces grad u of a linear u to round-off;
    TSPH does not (its error is printed and must be large)."""
    from csph.sph.correction import GRADIENT_KGC

    s = particle_set(dim, False)
    n = len(s["kind"])
    rng = np.random.default_rng(11)
    B = rng.normal(size=(dim, dim))
    u = s["position"] @ B.T + 0.3  # u_a = B_ab x_b + const, for every particle (walls included)
    errors = {}
    for name in ("tsph", "kgc"):
        if name == "kgc":
            correction, corrected = corrections(s, GRADIENT_KGC)
        else:
            correction, corrected = np.zeros((0, dim * dim)), np.zeros(0, bool)
        L = np.zeros((n, dim * dim))
        passes.velocity_gradient_and_density_rate(s["position"], u, u, s["density"], s["mass"], s["kind"],
                                                  s["nl"].start, s["nl"].index, n, s["h"], s["box"], s["per"], 0,
                                                  0.0, 30.0, np.zeros((0, dim)), True, correction, corrected, L,
                                                  np.zeros(n))
        fluid = s["kind"] == 0
        errors[name] = np.abs(L[fluid] - B.ravel()).max() / np.abs(B).max()
    print(f"{dim}D linear-field gradient error, max over fluid / max |B|: TSPH {errors['tsph']:.3g}, "
          f"KGC {errors['kgc']:.3g}")
    assert errors["kgc"] < 1e-12
    assert errors["tsph"] > 0.05


@pytest.mark.nojit
def test_momentum_is_conserved_by_tsph_and_not_by_the_corrected_gradient():
    """The corrected momentum equation is not antisymmetric in i, j, so KGC does not conserve momentum to
    round-off; TSPH does (docs/method.md, "The corrected schemes")."""
    from csph.sph.correction import GRADIENT_KGC

    s = particle_set(2, True)
    s["kind"][:] = 0  # all fluid, periodic in x, open in y: no external force
    n = len(s["kind"])
    s["nl"].build(s["position"], s["kind"], n)
    results = {}
    for name in ("tsph", "kgc"):
        if name == "kgc":
            correction, corrected = corrections(s, GRADIENT_KGC)
        else:
            correction, corrected = np.zeros((0, 4)), np.zeros(0, bool)
        acc = np.zeros((n, 2))
        passes.momentum_rate(s["position"], s["velocity"], s["velocity"], s["density"], s["pressure"],
                             np.zeros((n, 3)), s["mass"], s["kind"], s["nl"].start, s["nl"].index, n, s["h"], s["box"],
                             s["per"], 30.0, 0.1, 1.0, 0.5, 0.5, np.zeros(2), correction, corrected, acc)
        force = s["mass"][:, None] * acc
        results[name] = np.abs(force.sum(axis=0)).max() / np.abs(force).sum()
    assert results["tsph"] < 1e-14
    assert results["kgc"] > 1e-6


# every stress variant on every set; the Newtonian corrected variant (no stress, no gradient) on two,
# which keeps the compile work of this test down
FUSED_VARIANTS = [(dim, periodic, kgc, True) for dim, periodic in CASES for kgc in (False, True)] + [
    (2, True, True, False), (3, False, True, False)]


@pytest.mark.parametrize("dim,periodic,corrected_gradient,with_stress", nojit_2d(FUSED_VARIANTS))
def test_fused_stress_loop_matches_the_references(dim, periodic, corrected_gradient, with_stress):
    """The one loop of viscoelastic and corrected Newtonian runs (csph.sph.pair_rates): velocity
    gradient (with stress), density rate with delta-SPH diffusion, momentum with an extra stress (or
    none), artificial and Morris viscosity, on fluid rows."""
    from csph.sph.correction import GRADIENT_CSPH
    from csph.sph.loop_options import DIFFUSION_DELTA, VISCOSITY_MORRIS, LoopOptions
    from csph.sph.pair_rates import (KernelSupport, NeighbourRows, PairFields, PairParameters, PairRates,
                                     fused_rates_kernel)

    s = particle_set(dim, periodic)
    n = len(s["kind"])
    fluid = s["kind"] == 0
    if corrected_gradient:
        correction, corrected = corrections(s, GRADIENT_CSPH, walls_are_boundary=False)
        A = correction.reshape(n, dim, dim)
    else:
        correction, corrected, A = np.zeros((0, dim * dim)), np.zeros(0, bool), None
    rng = np.random.default_rng(9)
    ghost = rng.normal(size=s["velocity"].shape) * (s["kind"] == 1)[:, None]
    ghost[fluid] = s["velocity"][fluid]
    density_gradient = rng.normal(size=(n, dim))
    nsym = 3 if dim == 2 else 6
    stress = rng.normal(size=(n, nsym)) * 10 * with_stress
    full = np.zeros((n, dim, dim))
    for a in range(dim):
        for b in range(dim):
            full[:, a, b] = stress[:, passes.sym_index(dim, a, b)]
    body = np.arange(1.0, dim + 1)
    period, inverse = passes.period_arrays(s["box"], s["per"])
    if not with_stress:
        stress = np.zeros((0, 0))
    L = np.full((n, dim * dim), np.nan)
    drho = np.full(n, np.nan)
    acc = np.full((n, dim), np.nan)
    kernel = fused_rates_kernel(LoopOptions(dim, periodic, corrected_gradient, DIFFUSION_DELTA, True, VISCOSITY_MORRIS,
                                            polymer=with_stress))
    kernel(PairFields(s["position"], s["velocity"], ghost, s["density"], s["pressure"], s["mass"], s["kind"],
                      density_gradient, stress, np.zeros((0, dim * dim)), correction, corrected),
           NeighbourRows(s["nl"].start, s["nl"].index, n), KernelSupport(s["h"], period, inverse),
           PairParameters(0.1, 30.0, 0.1, 1.0, 0.5, 0.02, body),
           PairRates(drho, acc, L))
    L_ref, drho_ref = ref.velocity_gradient_and_density_rate(
        s["position"], s["velocity"], ghost, s["density"], s["mass"], s["kind"], s["h"], s["box"], s["per"],
        2, 0.1, 30.0, density_gradient, A, corrected)
    acc_ref = ref.momentum_rate(s["position"], s["velocity"], ghost, s["density"], s["pressure"], full, s["mass"],
                                s["kind"], s["h"], s["box"], s["per"], 30.0, 0.1, 1.0, 0.5, 0.02, body, A, corrected)
    if with_stress:
        np.testing.assert_allclose(L[fluid], L_ref[fluid], rtol=1e-9, atol=1e-9 * np.abs(L_ref).max())
    else:
        assert np.all(np.isnan(L))  # not written
    np.testing.assert_allclose(drho[fluid], drho_ref[fluid], rtol=1e-9, atol=1e-9 * np.abs(drho_ref).max())
    np.testing.assert_allclose(acc[fluid], acc_ref[fluid], rtol=1e-9, atol=1e-9 * np.abs(acc_ref).max())
    # wall rows carry nothing in this mode
    assert np.all(drho[~fluid] == 0) and np.all(acc[~fluid] == 0)
    if with_stress:
        assert np.all(L[~fluid] == 0)


@pytest.mark.nojit
def test_inlet_reserves_carry_no_extra_stress_and_no_polymer_stress_rate():
    """A reserve row lists only its fluid neighbours, so it has no velocity gradient of its own: its extra stress
    and polymer-stress rates are zero, whatever its rows held before (after a sort they hold another
    particle's), since the fluid beside the inlet reads the one and a released layer's first half step the other."""
    from csph.physics.rheology import XPP
    from csph.sph import polymer

    kind = np.array([passes.FLUID, passes.RESERVE, passes.WALL, passes.RESERVE], dtype=np.int8)
    n = len(kind)
    gradient = np.tile(np.array([0.0, 1.0, 0.5, 0.0]), (n, 1))  # 2D simple shear
    extra_stress = np.full((n, 3), np.nan)
    passes.newtonian_stress(gradient, kind, n, 2.0, extra_stress)
    assert np.all(extra_stress[kind == passes.RESERVE] == 0.0)
    assert np.allclose(extra_stress[0], [0.0, 0.0, 3.0]) and np.allclose(extra_stress[2], [0.0, 0.0, 3.0])

    params = np.array([[1.0, 0.01, 0.8, 1.0, 0.1]])  # G0, lambda0b, r, 2 / arms, alpha
    stress = np.zeros((n, 1, 4))
    for rates, state in ((polymer.polymer_stress_rates, stress),
                         (polymer.log_conformation_rates, np.zeros((n, 1, 4)))):
        rate = np.full((n, 1, 4), np.nan)
        rates(XPP, gradient, state, params, kind, n, rate)
        assert np.all(rate[kind != passes.FLUID] == 0.0), rates.__name__
        assert np.all(np.isfinite(rate[0])) and abs(rate[0, 0, 2]) > 0  # the fluid's shear stress grows
