"""Case builders and small helpers shared by several test modules (test modules import from here, never from
one another)."""

from __future__ import annotations

import copy
from pathlib import Path

import meshio
import numpy as np
import yaml

from csph.analysis.references import poiseuille_startup
from csph.case.checks import check_case
from csph.case.loader import load_case, load_case_text
from csph.engine.simulation import Simulation
from csph.errors import CaseError
from csph.sph.neighbours import NeighbourGrid, NeighbourList

CASES = Path(__file__).resolve().parents[1] / "cases"

# --- case files as dicts -----------------------------------------------------------------------

# A small valid 2D case: a box tank open at the top, half full of water.
VALID = {
    "name": "tank",
    "dimension": 2,
    "particles": {"spacing": 0.05, "smoothing_ratio": 1.3},
    "fluid": {"density": 1000.0, "kinematic_viscosity": 1.0e-6},
    "equation_of_state": {"form": "linear", "sound_speed": 40.0},
    "time": {"end": 0.5},
    "body_force": [0.0, -9.81],
    "walls": [{"type": "box", "min": [0.0, 0.0], "max": [1.0, 1.0], "open": ["+y"]}],
    "fluid_blocks": [{"min": [0.0, 0.0], "max": [1.0, 0.5]}],
    "output": {"every": 0.1},
}

# The same case written by hand, to know the lines of its values.
VALID_TEXT = """\
name: tank
dimension: 2
particles:
  spacing: 0.05
  smoothing_ratio: 1.3
fluid:
  density: 1000.0
  kinematic_viscosity: 1.0e-6
equation_of_state:
  form: linear
  sound_speed: 40.0
time:
  end: 0.5
body_force: [0.0, -9.81]
walls:
  - type: box
    min: [0.0, 0.0]
    max: [1.0, 1.0]
    open: [+y]
fluid_blocks:
  - min: [0.0, 0.0]
    max: [1.0, 0.5]
output:
  every: 0.1
"""
LINE = {  # line numbers of VALID_TEXT
    "particles": 3,
    "spacing": 4,
    "fluid": 6,
    "density": 7,
    "viscosity": 8,
    "sound_speed": 11,
    "time": 12,
    "end": 13,
    "walls0": 16,
    "walls0.max": 18,
    "block0": 21,
    "block0.max": 22,
}



def dump(data: dict) -> str:
    return yaml.safe_dump(data, sort_keys=False)


def loaded(data):
    """The case dict loaded as from a file."""
    return load_case_text(yaml.safe_dump(data), "case.yaml", [])


def errors(data):
    """The checks' errors of a case dict, or the loader's."""
    try:
        return check_case(loaded(data))[0]
    except CaseError as e:
        return e.messages


def case_errors(data: dict, overrides=()) -> list[str]:
    """Errors from loading, or else from the checks."""
    try:
        loaded_case = load_case_text(dump(data), "case.yaml", overrides)
    except CaseError as e:
        return e.messages
    return check_case(loaded_case)[0]


def edit(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def with_(path: str, value) -> dict:
    """VALID with one dotted path set."""
    data = copy.deepcopy(VALID)
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]
    cur = data
    for k in keys[:-1]:
        cur = cur[k]
    cur[keys[-1]] = value
    return data


# --- an inlet case -----------------------------------------------------------------------------

D0 = 1e-3


def slot_case(**inlet):
    """A 2D box open at the top with one inlet pouring down into it; `inlet` changes the inlet's entries."""
    spec = {"shape": "circle", "centre": [0.02, 0.05], "direction": [0, -1], "diameter": 0.006, "velocity": 0.5}
    spec.update(inlet)
    return {
        "name": "slot", "dimension": 2,
        "particles": {"spacing": D0},
        "fluid": {"density": 1000.0, "kinematic_viscosity": 1e-3},
        "equation_of_state": {"form": "linear", "sound_speed": 20.0},
        "time": {"end": 0.05},
        "body_force": [0.0, -9.81],
        "walls": [{"type": "box", "min": [0.0, 0.0], "max": [0.04, 0.05], "open": ["+y"]}],
        "inlets": [spec],
        "output": {"every": 0.01},
    }


# --- an STL surface ----------------------------------------------------------------------------

CUBE_FACES = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                       [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def box_surface(path, lo, hi, flip=False, drop=0, flip_one=False):
    """An ASCII STL of the box [lo, hi] (outward normals; inward with flip; the first `drop` faces left out;
    with flip_one the first triangle alone turned inwards)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    v = np.array([[lo[0], lo[1], lo[2]], [hi[0], lo[1], lo[2]], [hi[0], hi[1], lo[2]], [lo[0], hi[1], lo[2]],
                  [lo[0], lo[1], hi[2]], [hi[0], lo[1], hi[2]], [hi[0], hi[1], hi[2]], [lo[0], hi[1], hi[2]]])
    f = CUBE_FACES[:, ::-1] if flip else CUBE_FACES.copy()
    if flip_one:
        f[0] = f[0, ::-1]
    meshio.write(path, meshio.Mesh(v, [("triangle", f[drop:])]), binary=False)
    return path


# --- a jittered particle set for the pair loops ------------------------------------------------

def particle_set(dim, periodic, seed=0):
    rng = np.random.default_rng(seed)
    d0 = 0.1
    n_side = 9
    k = np.arange(n_side)
    grid = np.stack(np.meshgrid(*[k] * dim, indexing="ij"), -1).reshape(-1, dim)
    position = (grid + 0.5) * d0 + rng.uniform(-0.2, 0.2, grid.shape) * d0
    kind = np.where(grid[:, -1] < 2, 1, 0).astype(np.int8)  # two bottom layers are walls
    velocity = rng.normal(size=position.shape) * np.where(kind == 0, 1.0, 0.0)[:, None]
    density = 1000 * (1 + 0.01 * rng.normal(size=len(kind)))
    mass = 1000 * d0**dim * (1 + 0.05 * rng.uniform(size=len(kind)))
    pressure = rng.normal(size=len(kind)) * 100
    h = 1.3 * d0
    lower = np.zeros(dim)
    upper = np.full(dim, n_side * d0)
    per = np.zeros(dim, bool)
    if periodic:
        per[0] = True
    else:
        lower -= 0.5
        upper += 0.5
    grid_ = NeighbourGrid(lower, upper, 2 * h * 1.1, per)
    nl = NeighbourList(grid_, 2 * h, 0.2 * h)
    nl.build(position, kind, len(kind))
    return dict(position=position, velocity=velocity, density=density, mass=mass, kind=kind, pressure=pressure,
                h=h, nl=nl, box=grid_.box_length, per=per)


# --- shipped cases and the start-up Poiseuille error -------------------------------------------

def sim_of(case_file, *overrides):
    return Simulation(load_case(CASES / case_file, list(overrides)).case)


def poiseuille_error(n_across, *overrides, sims=None):
    """Worst |u - u_exact| / u_max at three times of the start-up; the run is appended to `sims` if given."""
    L, nu, F = 1e-3, 1e-6, 2e-4
    d0 = L / n_across
    sim = sim_of("poiseuille_newtonian.yaml", f"particles.spacing={d0}",
                 f"domain.max=[{12 * d0!r}, {L!r}]", f"fluid_blocks.0.max=[{12 * d0!r}, {L!r}]", *overrides)
    if sims is not None:
        sims.append(sim)
    umax = F * L**2 / (8 * nu)
    worst = 0.0
    for t in (0.0225, 0.1125, 1.0):
        sim.advance_to(t)
        fluid = sim.state.kind == 0
        y = sim.state.position[fluid, 1]
        u = sim.state.velocity[fluid, 0]
        worst = max(worst, np.abs(u - poiseuille_startup(y, t, L, nu, F)).max() / umax)
    return worst
