"""The eddy between neighbouring cylinders of the Oldroyd-B cylinder channel, and how it changes with We
(paper 4.1.1 (II), Fig. 6; docs/validation.md, "Oldroyd-B cylinders in a channel": the vortex grows with We).

Runs cases/cylinder_channel_oldroyd_b.yaml (Lr = 2.5: cylinders of radius 0.02 m, 0.05 m apart, in a
channel 0.08 m high) and a Newtonian twin of equal viscosity, then measures the recirculation in the
space between two cylinders from the stream function of the sampled velocity:

- u is sampled (Shepard, fluid and wall particles, walls at rest) on vertical lines across the cell
  between the two cylinder centres, in the upper half of the channel, and averaged over the last
  `--average` output times;
- psi(x, y) = integral of u dy' from the lower boundary of the fluid on that line: the centreline
  (a streamline, by symmetry) between the cylinders, the cylinder's surface elsewhere; both carry
  psi = 0, and psi at the wall is the flow rate Q of the half channel;
- an eddy is fluid whose streamlines close on themselves between the cylinders: psi < 0 there.

Printed per run: the flow rate Q, its spread over the lines (a check of the sampling: it is one
number in an incompressible flow), the eddy's strength -min(psi) / Q, its area as a share of the
fluid between the centres, and the largest backflow on the centreline between the cylinders
(-min u / mean velocity).

We = lambda U / r_c, with U the measured mean velocity of the channel (flow rate over height), is raised
by the driving force at a fixed lambda = 10 s (U is proportional to F in this Stokes flow), so a run at
We 0.6 costs what one at We 0.06 does. The published pair F = 5e-5 m/s^2, U = 1.2e-4 m/s does not hold
together: at that force the mean velocity is 1.2e-5 m/s (SPH, and the finite-difference reference
studies/cylinder_stokes_reference.py to 2 %), so the force of We 0.06 here is 4.9e-4 m/s^2, which gives the
published U and Re = 0.024. The sound speed grows as the square root of the force, which keeps the density
error of the pressure field where the case's is. The Newtonian twin at the same force tells what the
force's inertia alone does (Re goes from 0.024 to 0.4); the reference says it moves the Newtonian eddy by
less than 0.5 %.

The case has no density diffusion: its Molteni-Colagrossi term halves the Newtonian eddy at the smaller
sound speeds (docs/validation.md); `--set scheme.density_diffusion.form=molteni_colagrossi` puts it back.

The spacing is the 10 mm gap between the cylinders over --across-gap, which also divides the periodic
cell (0.05 m) and the channel (0.08 m) into whole numbers of particles.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from csph.analysis.study_references import CYLINDER_CHANNEL_MEAN_VELOCITY_PER_FORCE
from csph.analysis.sampling import shepard_sample
from csph.case.loader import load_case
from csph.engine.simulation import Simulation
from csph.sph.kinds import FLUID, WALL

LC, H, RC = 0.05, 0.08, 0.02  # cell length (Lr = 2.5), channel height, cylinder radius [m]
XC, YC = LC / 2, H / 2  # cylinder centre [m]
LAMBDA = 10.0  # the case's relaxation time [s]
# [m/s per m/s^2], Stokes flow of this geometry (studies/cylinder_stokes_reference.py)
MEAN_VELOCITY_PER_FORCE = CYLINDER_CHANNEL_MEAN_VELOCITY_PER_FORCE
# a force and sound speed whose density error was measured, 0.13 % (docs/stability.md) [m/s^2], [m/s]
CASE_FORCE, CASE_SOUND_SPEED = 5e-5, 0.05


def grid(dy: float, columns: int = 41):
    """Vertical lines between the centres of two neighbouring cylinders (x measured from the middle of the
    gap, which lies at x = 0 of the periodic cell), from the fluid's lower boundary to the wall."""
    xs = np.linspace(-XC, XC, columns)[1:-1]
    lines = []
    for x in xs:
        dx = XC - abs(x)  # horizontal distance to the nearer cylinder centre
        y0 = YC + np.sqrt(max(RC**2 - dx**2, 0.0)) if dx < RC else YC
        ys = np.arange(y0, H + 0.5 * dy, dy)
        ys[-1] = min(ys[-1], H)
        lines.append((x, ys))
    return lines


def sample_velocity(sim, lines):
    s = sim.state
    n = s.n_owned
    use = (s.kind[:n] == FLUID) | (s.kind[:n] == WALL)
    position = s.position[:n][use]
    u = np.where(s.kind[:n][use] == FLUID, s.velocity[:n][use, 0], 0.0)
    volume = s.mass[:n][use] / s.density[:n][use]
    points = np.concatenate([np.stack([np.mod(np.full(len(ys), x), LC), ys], axis=1) for x, ys in lines])
    return shepard_sample(position, u, volume, points, sim.options.h, period=np.array([LC, 0.0]))


def eddy_measures(lines, u):
    psi_lines, q_lines, k = [], [], 0
    for x, ys in lines:
        ui = np.nan_to_num(u[k:k + len(ys)])
        k += len(ys)
        psi = np.concatenate([[0.0], np.cumsum(0.5 * (ui[1:] + ui[:-1]) * np.diff(ys))])
        psi_lines.append(psi)
        q_lines.append(psi[-1])
    q = float(np.median(q_lines))
    all_psi = np.concatenate(psi_lines)
    # share of the fluid inside closed streamlines: each sample stands for dy of its line (the lines are
    # equally spaced in x, so dx cancels)
    sample_height = np.concatenate([np.r_[np.diff(ys), np.diff(ys)[-1:]] for _, ys in lines])
    eddy_area = float(np.sum(sample_height[all_psi < -1e-4 * q]))
    area = float(np.sum(sample_height))
    middle = len(lines) // 2  # the line x = 0, midway between the cylinders
    start = sum(len(ys) for _, ys in lines[:middle])
    u_middle = u[start:start + len(lines[middle][1])]
    mean = q / (H / 2)  # mean velocity of the half channel
    return {
        "flow_rate": q,
        "flow_rate_spread": float((np.max(q_lines) - np.min(q_lines)) / q),
        "eddy_strength": float(max(0.0, -all_psi.min()) / q),
        "eddy_area_share": eddy_area / area,
        # on the line midway between the cylinders: the largest backflow and the velocity on the centreline
        "midway_backflow": float(max(0.0, -np.nanmin(u_middle)) / mean),
        "midway_centreline_u": float(u_middle[0] / mean),
    }


def run(spacing: float, model: str, we: float, end: float, average: int, window: float, dy: float,
        extra: tuple[str, ...] = ()):
    force = we * RC / LAMBDA / MEAN_VELOCITY_PER_FORCE
    # the density error comes from rho0 c^2 against the pressures the force drives; c grows as sqrt(F), at
    # 1 / 2.5 of the measured pair's ratio (about 1 % density error)
    sound_speed = float(CASE_SOUND_SPEED * np.sqrt(force / CASE_FORCE) / 2.5)
    overrides = [f"particles.spacing={spacing!r}", f"body_force=[{force!r}, 0.0]", f"time.end={end!r}",
                 f"equation_of_state.sound_speed={sound_speed!r}"]
    if model == "newtonian":
        overrides += ["fluid.model=newtonian", "fluid.solvent_ratio=null", "fluid.modes=null"]
    overrides += list(extra)  # after the script's own, so that they win
    sim = Simulation(load_case("cases/cylinder_channel_oldroyd_b.yaml", overrides).case)
    lines = grid(dy)
    t0 = time.perf_counter()
    samples = []
    density, viscosity = sim.case.fluid.density, sim.case.fluid.kinematic_viscosity
    density_error = 0.0
    for t in np.linspace(end - window, end, average) if average > 1 else [end]:
        sim.advance_to(t)
        samples.append(sample_velocity(sim, lines))
        fluid = sim.state.kind[:sim.state.n_owned] == FLUID
        density_error = max(density_error,
                            float(np.abs(sim.state.density[:sim.state.n_owned][fluid] / density - 1.0).max()))
    out = eddy_measures(lines, np.mean(samples, axis=0))
    measured_we = LAMBDA * out["flow_rate"] / (H / 2) / RC
    out.update(density_diffusion=sim.case.scheme.density_diffusion.form, model=model,
               we=measured_we if model != "newtonian" else 0.0, we_of_the_force=measured_we,
               reynolds=out["flow_rate"] / (H / 2) * RC / viscosity, density_error=density_error,
               body_force=force, sound_speed=sound_speed, spacing=spacing,
               fluid=int(np.count_nonzero(sim.state.kind == 0)), steps=sim.step_count,
               seconds=round(time.perf_counter() - t0, 1))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--across-gap", type=int, default=14, help="particles across the 10 mm gap")
    ap.add_argument("--we", default="0.06,0.6")
    ap.add_argument("--end", type=float, default=60.0)
    ap.add_argument("--average", type=int, default=13, help="samples averaged, equally spaced over --window")
    ap.add_argument("--window", type=float, default=12.0, help="the last seconds of the run averaged over")
    ap.add_argument("--newtonian", action="store_true", help="also run the Newtonian twin at each force")
    ap.add_argument("--only-newtonian", action="store_true",
                    help="run only the Newtonian twin (to run the pair as two processes, one per core)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a further case override (repeatable), e.g. equation_of_state.sound_speed=0.2")
    ap.add_argument("--json")
    args = ap.parse_args()
    results = []
    spacing = 0.01 / args.across_gap
    dy = 0.25 * spacing
    for we in (float(w) for w in args.we.split(",")):
        models = ("oldroyd_b", "newtonian") if args.newtonian else ("oldroyd_b",)
        for model in ("newtonian",) if args.only_newtonian else models:
            r = run(spacing, model, we, args.end, args.average, args.window, dy, tuple(args.set))
            r["overrides"] = args.set
            results.append(r)
            print(json.dumps(r), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
