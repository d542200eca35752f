"""Jet buckling (VALIDATION.md 11) in its plane form: a viscous jet compressed by the floor folds at low
Reynolds number and large fall height, and stays straight at high Reynolds number.

cases/jet_2d.yaml at D / 4: a slot jet of D = 4 mm falling 7 cm (L_z / D = 17.5) at U = 1 m/s. At
Re = 0.4 (Cruickshank's criterion: buckling below Re of about 1.2 and above H / D of about 7.2) the
column above the pile swings from side to side; at Re = 40 it stays on the axis. The measure is
diagnostics' inlet0_bend: the largest offset from the nozzle's axis of the column's centroid in slices
D thick, from the exit down to the top of the pile (csph.analysis.fill.column_bend).

Measured at D / 4 in the test's 4 cm box (stop 15), median over t = 0.15 to 0.3 s, CSPH:
- Re 0.4: 2.80 mm with the case's split viscosity, 1.85 mm with the stress form, 1.48 mm with the stress
  form and TSPH;
- Re 40: 0.24 mm (split), 0.28 mm (stress).
With the Laplacian (morris) viscosity the Re 0.4 jet gives 0.39 mm here and at most 0.13 mm at D / 8
(5 cm box), where the stress form gives 1.1 to 2.5 mm: morris stiffens the column against bending,
which is why the case uses split and csph warns about morris for free surfaces at low Reynolds number.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from csph.analysis.fill import FillMeasures
from csph.case.loader import load_case
from csph.engine.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
D = 0.004
COARSE = ["particles.spacing=1e-3", "walls.0.max=[0.04, 0.07]", "inlets.0.centre=[0.02, 0.07]"]


def bends(overrides, times):
    case = load_case(ROOT / "cases" / "jet_2d.yaml", COARSE + list(overrides)).case
    sim = Simulation(case)
    fill = FillMeasures(case, sim.scene)
    out = []
    for t in times:
        sim.advance_to(t)
        row = fill.measure(sim.state, sim.system.neighbours.outside, t)
        assert row["lost_particles"] == 0
        out.append(row["inlet0_bend"])
    return np.array(out)


TIMES = np.round(np.arange(0.15, 0.3001, 0.01), 6)


def test_a_plane_jet_at_low_reynolds_number_folds_and_at_high_does_not():
    folding = bends([], TIMES)
    straight = bends(["fluid.kinematic_viscosity=1e-4"], TIMES)
    # Re = 0.4: the column swings by more than D / 4 (measured: 0.70 D)
    assert np.median(folding) > D / 4, folding
    # Re = 40: it stays within D / 8 of the axis (measured: D / 17)
    assert np.median(straight) < D / 8, straight


def test_the_bend_measure_sees_a_column_off_the_axis_and_stops_at_the_pile():
    from types import SimpleNamespace

    from csph.analysis.fill import column_bend

    g = SimpleNamespace(centre=np.array([0.0, 0.1]), normal=np.array([0.0, -1.0]))
    d0 = D / 8
    # a column D wide from the exit down to 6 cm, shifted by x(s) = 1 mm * s / 6 cm, on a pile 10 D wide
    s_col = np.arange(0.0, 0.06, d0)
    lateral = np.arange(-D / 2 + d0 / 2, D / 2, d0)
    col = np.array([[a + 1e-3 * s / 0.06, 0.1 - s] for s in s_col for a in lateral])
    pile = np.array([[a, y] for y in np.arange(0.0, 0.1 - 0.06, d0) for a in np.arange(-5 * D, 5 * D, d0)])
    x = np.vstack([col, pile])
    s = (x - g.centre) @ g.normal
    bend = column_bend(x, s, g, D, 0.1)
    # the lowest column slice, its centre about 0.058 m below the exit, is about 0.97 mm off
    assert 0.9e-3 < bend < 1.0e-3, bend
    # the pile's slices are spread wide and are not counted: a pile off the axis does not count
    shifted = np.vstack([col, pile + [3 * D, 0.0]])
    assert abs(column_bend(shifted, (shifted - g.centre) @ g.normal, g, D, 0.1) - bend) < 1e-12
    # a straight column on the axis has no bend
    straight = np.array([[a, 0.1 - s] for s in s_col for a in lateral])
    assert column_bend(straight, (straight - g.centre) @ g.normal, g, D, 0.1) < 1e-12
