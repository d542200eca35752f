"""Jet buckling (docs/scenes.md) in its plane form: a viscous jet compressed by the floor folds at low
Reynolds number and large fall height, and stays straight at high Reynolds number.

cases/jet_2d.yaml at D / 4: a slot jet of D = 4 mm falling 7 cm (L_z / D = 17.5) at U = 1 m/s. At
Re = 0.4 (Cruickshank's criterion: buckling below Re of about 1.2 and above H / D of about 7.2) the
column swings from side to side as it lays down its folds; at Re = 40 it stays on the axis. The measures
are diagnostics' inlet0_bend and inlet0_excursion (csph.analysis.fill.jet_rope): the largest offset from
the nozzle's axis of the jet's centroid, in sections of one width D of released layers, from the exit
down to where it lands on the pile, and the offset where it lands (the contact point), each the mean of
four walks with shifted section boundaries. The contact point swings through the axis with each fold,
so a window of it is summarised by its amplitude (90th percentile, excursion_amplitude).

Measured at D / 4 in the test's 4 cm box, over t = 0.15 to 0.3 s, inlet kicks with seeds 1 (the case's),
2 and 3 (`--set inlets.0.perturbation.seed=2`):
- Re 0.4: bend median 1.10, 1.09 and 1.30 D; contact point amplitude 1.60, 2.31 and 1.49 D;
- Re 40: bend median 0.05, 0.05 and 0.06 D; amplitude 0.06, 0.07 and 0.10 D.
A slice across the axis would average the two limbs of a fold and put the jet near the axis, so the
measures walk the rope instead (test_the_contact_point_follows_the_rope_through_a_fold_and_leaves_out_the_pile).
With the Laplacian (morris) viscosity the Re 0.4 jet stays straight (docs/method.md, "Viscosity at a free
surface"): Morris's condition at the free surface (zero normal velocity gradient, not zero traction)
stiffens the column against bending, which is why the case uses split and csph warns about morris for
free surfaces at low Reynolds number.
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


def jet_measure(case_file, overrides, times, columns):
    """diagnostics' `columns` of the case at each of `times` (an array per column), checking that no particle
    is lost."""
    case = load_case(ROOT / "cases" / case_file, list(overrides)).case
    sim = Simulation(case)
    fill = FillMeasures(case, sim.scene)
    out = {c: [] for c in columns}
    for t in times:
        sim.advance_to(t)
        row = fill.measure(sim.state, sim.system.neighbours.outside, t)
        assert row["lost_particles"] == 0
        for c in columns:
            out[c].append(row[c])
    return [np.array(out[c]) for c in columns]


def plane_jet(overrides, times):
    """(bend, contact point) of the plane jet."""
    return jet_measure("jet_2d.yaml", COARSE + list(overrides), times, ["inlet0_bend", "inlet0_excursion"])


TIMES = np.round(np.arange(0.15, 0.3001, 0.01), 6)


def test_a_plane_jet_at_low_reynolds_number_folds_and_at_high_does_not():
    from csph.analysis.fill import excursion_amplitude

    folding, folding_contact = plane_jet([], TIMES)
    straight, straight_contact = plane_jet(["fluid.kinematic_viscosity=1e-4"], TIMES)
    # the bounds: Re = 40 stays within D / 4 of the axis (measured: bend 0.05 D, contact point's
    # amplitude 0.06 D), Re = 0.4 folds wider than D (bend 1.10 D, amplitude 1.60 D; with the kicks' seeds 2
    # and 3 bend 1.09 and 1.30 D, amplitude 2.31 and 1.49 D)
    assert np.median(straight) < D / 4, straight
    assert np.median(folding) > D, folding
    assert excursion_amplitude(straight_contact) < D / 4, straight_contact
    assert excursion_amplitude(folding_contact) > D, folding_contact


def test_the_contact_point_follows_the_rope_through_a_fold_and_leaves_out_the_pile():
    """jet_rope walks the jet in the order it left the nozzle, one inlet width of layers at a time, so
    each limb of a fold is a section of its own: a slice across the axis through the fold would hold
    both limbs and put the contact point between them, on the axis."""
    from types import SimpleNamespace

    from csph.analysis.fill import jet_rope

    g = SimpleNamespace(centre=np.array([0.0, 0.1]), normal=np.array([0.0, -1.0]))
    d0 = D / 8
    across = np.arange(-D / 2 + d0 / 2, D / 2, d0)
    section = len(across) * 8  # the layers of one width D

    def layers(depths, offset):
        return [[a + offset(z), 0.1 - z] for z in depths for a in across]

    def measure(rope, rest, rope_speed=0.5, phases=1, trace=None):
        """rope: positions newest first, falling at rope_speed; rest: older fluid at rest. One walk (phases=1),
        whose sections end where the synthetic rope's limbs do: the walk's rules, exactly."""
        x = np.array(rope + rest)
        ids = np.arange(len(x))[::-1]
        u = np.zeros_like(x)
        u[: len(rope), 1] = -rope_speed
        return jet_rope(x, u, ids, (x - g.centre) @ g.normal, g, D, section, 1.0, phases=phases,
                        layer=len(across), trace=trace)

    column = np.arange(0.0, 96 * d0, d0) + d0 / 2  # 12 sections down the axis, to 4.8 cm
    down_the_axis = layers(column, lambda z: 0.0)
    # the fold: the rope goes on 3 mm to the right for two sections, then comes back up 3 mm to the left
    right = layers(column[-1] + d0 * np.arange(1, 17), lambda z: 3e-3)
    left = layers(column[-1] + d0 * np.arange(16, 0, -1), lambda z: -3e-3)
    pile = [[a, y] for y in np.arange(0.0, 0.1 - 0.065, d0) for a in np.arange(-5 * D, 5 * D, d0)]
    contact, bend = measure(down_the_axis + right + left, pile)
    assert abs(contact - 3e-3) < 1e-12 and abs(bend - 3e-3) < 1e-12
    # the trace: the walk's sections down to the one that ends it (the pile at rest: landed); the contact
    # point is the last before
    trace = []
    assert measure(down_the_axis + right + left, pile, trace=trace) == (contact, bend)
    assert [end for *_, end in trace] == [""] * (len(trace) - 1) + ["slow"] and len(trace) == 17
    assert abs(trace[-2][1] - contact) < 1e-12 and trace[-2][2] == 0.5
    # a slice through the fold holds both limbs: its centroid is on the axis
    limbs = np.array(right + left)
    in_slice = np.abs(limbs[:, 1] - limbs[0, 1]) < d0 / 2
    assert abs(limbs[in_slice, 0].mean()) < 1e-12
    # the pile at rest does not count, wherever it lies
    assert measure(down_the_axis + right + left, [[a + 3 * D, y] for a, y in pile]) == (contact, bend)
    # a column leaning 1 mm over its length: the contact point is its last section's centroid
    leaning = layers(column, lambda z: 1e-3 * z / column[-1])
    contact, bend = measure(leaning, pile)
    last = np.array(leaning[-section:])[:, 0].mean()
    assert abs(contact - last) < 1e-12 and abs(bend - contact) < 1e-12
    # a rope that plunges into the pile (or a pool) and goes on down in it: its contact point is where it
    # meets the pile's top, not where it goes inside (the slab there spreads ten widths wide)
    to_the_top = layers(np.arange(0.0, 128 * d0, d0) + d0 / 2, lambda z: 0.0)
    plunging = layers(128 * d0 + d0 / 2 + d0 * np.arange(1, 17), lambda z: 5e-3)
    assert measure(to_the_top + plunging, pile) == (0.0, 0.0)
    # a straight column has no offset; a rope slower than a tenth of the inlet speed has landed
    assert measure(down_the_axis, pile) == (0.0, 0.0)
    assert measure(down_the_axis + right + left, pile, rope_speed=0.05) == (0.0, 0.0)

    # where the sections' boundaries fall along the rope moves a single walk's contact point; the mean over
    # four walks with shifted boundaries (the default) hardly moves. A rope falls down the axis, bends out
    # to 3 mm over three sections and lands, going on sideways at rest along the pile's top; lengthening
    # its fall by 0 to 7 layers shifts the boundaries through a whole section.
    def landing(extra_layers, phases):
        fall = np.arange(0.0, (64 + extra_layers) * d0, d0) + d0 / 2
        bend_out = fall[-1] + d0 * np.arange(1, 25)
        rope = layers(fall, lambda z: 0.0) + layers(bend_out, lambda z: 3e-3 * (z - fall[-1]) / (24 * d0))
        laid = [[3e-3 + d0 * (k + 1), 0.1 - bend_out[-1] + a] for k in range(40) for a in across]
        return measure(rope, laid, phases=phases)[0]

    single = np.array([landing(extra, 1) for extra in range(8)])
    mean_of_four = np.array([landing(extra, 4) for extra in range(8)])
    # measured: single walks 2.44 to 4.30 mm, four walks 3.07 to 3.34 mm
    assert np.ptp(single) > 1e-3
    assert np.ptp(mean_of_four) < 0.4e-3 and np.all(np.abs(mean_of_four - 3.2e-3) < 0.3e-3), mean_of_four


def test_the_excursion_amplitude_is_a_fold_s_half_width_and_a_coil_s_radius():
    """A folding contact point swings through the axis: its median distance is 0.71 of the half-width, its
    90th percentile 0.99 of it; a coiling one stays at the coil's radius; one splash does not count."""
    from csph.analysis.fill import excursion_amplitude

    phase = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False)
    fold = np.abs(1.2 * D * np.sin(phase))
    assert abs(np.median(fold) / (1.2 * D) - np.sin(np.pi / 4)) < 0.01
    assert abs(excursion_amplitude(fold) / (1.2 * D) - np.sin(0.45 * np.pi)) < 0.01
    coil = np.full(16, 0.9 * D) + 0.05 * D * np.sin(np.arange(16))
    assert abs(excursion_amplitude(coil) - 0.9 * D) < 0.05 * D
    splash = np.concatenate([coil[:15], [5 * D]])
    assert excursion_amplitude(splash) < D
    assert excursion_amplitude([]) == 0.0


# --- the round jet (cases/jet_coiling.yaml) at D / 4 ------------------------------------------------------

COARSE_3D = ["particles.spacing=1e-3", "walls.0.max=[0.03, 0.03, 0.07]", "inlets.0.centre=[0.015, 0.015, 0.07]",
             "inlets.0.perturbation={amplitude: 0.05, seed: 1}"]


# from about twice the landing time (0.07 s) to the paper's end time
TIMES_3D = np.round(np.arange(0.15, 0.4501, 0.01), 6)


def contact_points(overrides, times):
    return jet_measure("jet_coiling.yaml", COARSE_3D + list(overrides), times, ["inlet0_excursion"])[0]


@pytest.mark.slow
@pytest.mark.timeout(3 * 3600)
def test_a_round_jet_at_low_reynolds_number_buckles_and_at_high_does_not():
    """The 3D analogue of the plane test, with its bounds, in the 3 x 3 x 7 cm box at D / 4 with the
    case's stress viscosity and CSPH, over t = 0.15 to 0.45 s (the paper's end time; 509 s a run at Re 0.4
    and 713 s at Re 40 on one thread). The excursion is the contact point's amplitude, the 90th
    percentile of its distances from the axis (csph.analysis.fill.excursion_amplitude): the Re 0.4 jet lays
    its rope in loops and folds whose contact point passes near the axis between swings, so its median is
    lower. Measured (`csph run` with the same overrides): amplitude at Re 0.4 1.24 D (kicks' seed 1;
    1.14 and 1.02 D with seeds 2 and 3), median 0.85 D; at Re 40 0.16 D, median 0.11 D. At D / 6 and D / 8
    the Re 0.4 amplitude is 1.15 and 1.04 D (docs/scenes.md). The slow test takes about 1,730 s on one
    thread beside two other runs."""
    from csph.analysis.fill import excursion_amplitude

    buckling = contact_points([], TIMES_3D)
    straight = contact_points(["fluid.kinematic_viscosity=1e-4"], TIMES_3D)
    assert excursion_amplitude(straight) < D / 4, straight
    assert excursion_amplitude(buckling) > D, buckling
    assert np.median(buckling) > 4 * np.median(straight), (buckling, straight)


def test_csph_info_reports_the_contact_point_from_the_landing_on():
    """`csph info` summarises inlet{k}_excursion over the outputs from the front's landing (the jet length
    within 2 % of its largest) to the end: median, amplitude and largest, in mm and in inlet widths."""
    from types import SimpleNamespace

    from csph.analysis.run_info import _jet_lines

    time = np.round(np.arange(0.0, 0.451, 0.01), 6)
    length = np.minimum(time / 0.06, 1.0) * 0.07
    excursion = np.where(time < 0.06, 0.0, np.abs(1.2 * D * np.sin(40.0 * time)))
    excursion[time < 0.06] = 9.0 * D  # before the landing: not counted
    case = SimpleNamespace(inlets=[SimpleNamespace(shape="circle", diameter=D)])
    (line,) = _jet_lines({"time": time, "inlet0_jet_length": length, "inlet0_excursion": excursion}, case)
    after = excursion[time >= 0.06 - 1e-9]
    assert "t = 0.06 s" in line and f"({len(after)} outputs)" in line
    assert f"({np.percentile(after, 90) / D:.2f})" in line and f"({np.median(after) / D:.2f} widths)" in line
    assert f"at most {after.max() * 1e3:.3g} mm" in line
    # a run without inlets, or whose jet has not left the nozzle, has no such line
    assert _jet_lines({"time": time}, SimpleNamespace(inlets=[])) == []
    assert _jet_lines({"time": time, "inlet0_jet_length": 0 * time, "inlet0_excursion": 0 * time}, case) == []


def test_the_contact_window_starts_where_the_jet_has_landed():
    """csph info's coil figures are taken from the first output whose front is within 2 % of its reach."""
    from types import SimpleNamespace

    from csph.analysis.fill import contact_after_landing
    from csph.analysis.run_info import _jet_lines

    time = np.arange(6) * 0.01
    length = np.array([0.0, 0.02, 0.05, 0.069, 0.07, 0.07])
    excursion = np.array([0.0, 0.0, 0.0, 0.001, 0.004, 0.002])
    landed, after = contact_after_landing(length, excursion, time)
    assert landed == pytest.approx(0.03) and list(after) == [0.001, 0.004, 0.002]
    assert contact_after_landing(np.zeros(4), np.zeros(4), time[:4]) is None
    inlet = SimpleNamespace(shape="circle", diameter=0.004)
    diag = {"time": time, "inlet0_jet_length": length, "inlet0_excursion": excursion}
    (line,) = _jet_lines(diag, SimpleNamespace(inlets=[inlet]))
    assert "at t = 0.03 s" in line and "median 2 mm (0.50 widths)" in line and "at most 4 mm (1.00)" in line
