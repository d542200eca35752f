"""The cheap runs of the stability matrix (docs/stability.md): each either stays bounded or is stopped
by the blow-up guard with the check that limits it, never silent garbage."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from csph.cli import app

CASES = Path(__file__).resolve().parents[1] / "cases"


@pytest.mark.parametrize("case,sets,check", [
    # Ma = 0.3 on the dam break: 10.3 % compression at the wall's foot at t = 0.065 s
    ("dam_break.yaml", ["equation_of_state.sound_speed=3.53"], "density-error"),
    # the same with one evaluation a step: the guard's measures come from the midpoint evaluation
    ("dam_break.yaml", ["equation_of_state.sound_speed=3.53", "time.integrator=extrapolated_midpoint"], "density-error"),
    # h = d0 on the Taylor-Green vortex at 25 across, with shifting leaving particles in voids alone (as before stop
    # 20; the confined case's default now shifts them and the run finishes): the particles clump at the stagnation
    # points by t = 0.12 s
    ("taylor_green.yaml", ["particles.smoothing_ratio=1.0", "particles.spacing=0.04", "time.end=0.5",
                           "scheme.particle_shifting.free_surface=divergence"], "density-error"),
])
def test_extreme_runs_are_stopped_by_the_guard_with_their_cause(tmp_path, case, sets, check):
    args = ["run", str(CASES / case), "-o", str(tmp_path / "run"), "--no-progress"]
    for s in sets:
        args += ["--set", s]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 3, r.output
    assert f"({check})" in r.output and "Mach number" in r.output and "Crash snapshot" in r.output


@pytest.mark.parametrize("case,sets,largest", [
    # Ma = 0.1 on the dam break, before the surge reaches the far wall: 1.9 % at most (at the impact, t = 0.23 s,
    # the guard stops it: docs/stability.md)
    ("dam_break.yaml", ["equation_of_state.sound_speed=10.6", "time.end=0.15"], 0.03),
    ("dam_break.yaml", ["equation_of_state.sound_speed=10.6", "time.end=0.15", "time.integrator=extrapolated_midpoint"],
     0.03),
    # We = 100 in the start-up Oldroyd-B channel, CSPH: bounded, 1.4e-4
    ("poiseuille_oldroyd_b.yaml", ["fluid.modes.0.relaxation_time=4000", "particles.spacing=1e-4",
                                   "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                   "scheme.gradient=csph", "time.end=0.2"], 0.01),
    # the same with the log-conformation update
    ("poiseuille_oldroyd_b.yaml", ["fluid.modes.0.relaxation_time=4000", "particles.spacing=1e-4",
                                   "domain.max=[1.2e-3, 1.0e-3]", "fluid_blocks.0.max=[1.2e-3, 1.0e-3]",
                                   "scheme.gradient=csph", "scheme.polymer_stress_form=log_conformation",
                                   "time.end=0.2"], 0.01),
    # Re = 0.01 in the start-up Newtonian channel at 20 across: 1e-5 (and 1.23 % from the analytic flow)
    ("poiseuille_newtonian.yaml", ["fluid.kinematic_viscosity=1.58e-6", "particles.spacing=5e-5",
                                   "domain.max=[6e-4, 1e-3]", "fluid_blocks.0.max=[6e-4, 1e-3]"], 0.001),
])
def test_moderate_runs_stay_bounded(tmp_path, case, sets, largest):
    from csph.io.diagnostics import read_diagnostics

    args = ["run", str(CASES / case), "-o", str(tmp_path / "run"), "--no-progress"]
    for s in sets:
        args += ["--set", s]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    diag = read_diagnostics(tmp_path / "run" / "diagnostics.csv")
    assert diag["max_density_error"].max() < largest
    assert diag["lost_particles"].max() == 0
