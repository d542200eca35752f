"""The initial state a fluid block starts from: the hydrostatic column (csph.scene.build)."""

import numpy as np
import pytest

from csph.physics.eos_inverse import EOS_CODES, density_of_pressure, rest_pressure
from csph.scene.build import build_scene
from tests.helpers import loaded

G, RHO0, C = 9.81, 1000.0, 20.0


def column_case(form, height, spacing=0.04):
    eos = {"form": form, "sound_speed": C}
    if form == "tait":
        eos["tait_exponent"] = 7.0
    return {
        "name": "column", "dimension": 2,
        "particles": {"spacing": spacing, "smoothing_ratio": 1.5},
        "fluid": {"density": RHO0, "kinematic_viscosity": 1e-2},
        "equation_of_state": eos,
        "time": {"end": 1.0},
        "output": {"every": 0.5},
        "body_force": [0.0, -G],
        "walls": [{"type": "box", "min": [0.0, 0.0], "max": [0.4, 0.8], "open": ["+y"]}],
        "fluid_blocks": [{"min": [0.0, 0.0], "max": [0.4, height], "hydrostatic": True}],
    }


def integrated_density(form, depth):
    """rho at `depth` from dp/d(depth) = rho(p) g by fourth-order Runge-Kutta on the inverse equation of state,
    from the rest pressure at the surface: an independent check of the closed forms the scene uses."""
    code = EOS_CODES[form]
    rho = lambda p: density_of_pressure(code, p, RHO0, C, 0.0, 7.0)  # noqa: E731
    p = rest_pressure(code, RHO0, C, 0.0, 7.0)
    steps = 4000
    dz = depth / steps
    for _ in range(steps):
        k1 = G * rho(p)
        k2 = G * rho(p + 0.5 * dz * k1)
        k3 = G * rho(p + 0.5 * dz * k2)
        k4 = G * rho(p + dz * k3)
        p = p + dz / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return float(rho(p))


@pytest.mark.parametrize("form", ["linear", "quadratic", "tait"])
def test_a_hydrostatic_column_starts_with_the_density_that_carries_its_weight(form):
    """Each particle of a 0.48 m column takes the density of its depth below the lattice's top in the
    weakly compressible fluid's own hydrostatic balance (1.2 % denser than rho0 at the floor at c = 20 m/s),
    and the mass of its cell at that density, so its volume is d0^2."""
    scene = build_scene(loaded(column_case(form, 0.48)).case)
    fluid = scene.kind == 0
    depth = 0.48 - scene.position[fluid, 1]
    for k in np.flatnonzero(np.isin(np.round(depth, 6), [0.02, 0.26, 0.46])):
        assert scene.density[fluid][k] == pytest.approx(integrated_density(form, depth[k]), rel=1e-9)
    assert np.allclose(scene.mass[fluid] / scene.density[fluid], 0.04**2, rtol=1e-12)
    # the incompressible pressure rho0 g depth would leave the column short of its weight at the floor
    code = EOS_CODES[form]
    floor = np.argmax(depth)
    incompressible = density_of_pressure(code, rest_pressure(code, RHO0, C, 0.0, 7.0) + RHO0 * G * depth[floor],
                                         RHO0, C, 0.0, 7.0)
    assert scene.density[fluid][floor] - RHO0 > (1 + 0.5 * G * depth[floor] / C**2 * 0.9) * (incompressible - RHO0)


def test_a_block_that_is_not_a_whole_number_of_spacings_starts_hydrostatic_from_its_lattice_s_top():
    """12.5 spacings of height hold 12 rows, 0.48 m: the pressure is measured from there, not from the
    block's 0.5 m, which would start the column 4 % of rho0 g H out of balance."""
    half = build_scene(loaded(column_case("linear", 0.5)).case)
    whole = build_scene(loaded(column_case("linear", 0.48)).case)
    assert half.position[half.kind == 0, 1].max() == pytest.approx(0.46)
    assert np.array_equal(half.density, whole.density)
    surface_given = column_case("linear", 0.5)
    surface_given["fluid_blocks"][0]["surface"] = 0.5
    given = build_scene(loaded(surface_given).case)
    fluid = given.kind == 0
    assert given.density[fluid][0] == pytest.approx(integrated_density("linear", 0.5 - given.position[fluid][0, 1]))
