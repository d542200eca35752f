"""`csph study`: variants run, errors measured against the reference, Pareto front marked, resumable."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from csph.cli import app
from csph.study import _mark_pareto

CASES = Path(__file__).resolve().parents[1] / "cases"
runner = CliRunner()


def test_a_spin_down_study_measures_error_falling_with_resolution_and_resumes(tmp_path):
    out = tmp_path / "study"
    args = ["study", str(CASES / "spin_down.yaml"), "--vary", "particles.spacing=0.1,0.05", "-o", str(out)]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    with open(out / "study.csv") as f:
        rows = list(csv.DictReader(f))
    assert [row["status"] for row in rows] == ["finished", "finished"]
    coarse, fine = (float(row["error"]) for row in rows)
    # measured: 3.56 % at 10 rings, 1.41 % at 20 (tests/test_validation.py)
    assert fine < 0.5 * coarse and fine < 0.02
    assert float(rows[1]["particle_steps"]) > float(rows[0]["particle_steps"])
    assert 0 < float(rows[1]["max_density_error"]) < 0.05  # the run's largest, tracked step by step
    assert (out / "study.png").is_file() and "| 0.05 | finished |" in (out / "study.md").read_text()
    again = runner.invoke(app, args)
    assert again.exit_code == 0 and again.output.count("done before, kept") == 2


def test_a_study_s_error_label_states_the_span_measured(tmp_path):
    # Taylor-Green's decay rate is measured to t = 0.5 s or to the end time when that is sooner: the label says which
    out = tmp_path / "study"
    r = runner.invoke(app, ["study", str(CASES / "taylor_green.yaml"), "--vary", "particles.spacing=0.1",
                            "--set", "time.end=0.05", "-o", str(out)])
    assert r.exit_code == 0, r.output
    (result,) = [json.loads(p.read_text()) for p in (out / "variants").glob("*/result.json")]
    assert result["status"] == "finished"
    label = "|decay rate - exact| / exact of the Taylor-Green vortex over t = 0 to 0.05 s"
    assert result["measure"] == label and label in (out / "study.md").read_text().splitlines()


def test_the_short_references_label_what_they_measured():
    # the measures taken at set times take those before the end time, and their labels name them
    from csph.analysis.study_references import REFERENCES
    from csph.case.loader import load_case
    from csph.engine.simulation import Simulation

    case = load_case(CASES / "spin_down.yaml", ("particles.spacing=0.1", "time.end=0.25")).case
    assert REFERENCES["spin_down"](Simulation(case))[1].endswith("(Omega R) over t = 0.1 to 0.2 s")
    case = load_case(CASES / "taylor_green.yaml", ("particles.spacing=0.1",)).case
    assert REFERENCES["taylor_green"](Simulation(case))[1].endswith("Taylor-Green vortex over t = 0 to 0.5 s")


def test_the_pareto_front_keeps_only_undominated_variants():
    rows = [{"status": "finished", "run_seconds": w, "error": e} for w, e in ((1, 0.1), (2, 0.05), (3, 0.08), (4, 0.01))]
    rows.append({"status": "blow-up"})
    _mark_pareto(rows)
    assert [r["pareto"] for r in rows] == [True, True, False, True, False]


def test_a_study_of_a_case_without_reference_or_with_a_bad_key_is_refused(tmp_path):
    r = runner.invoke(app, ["study", str(CASES / "quickstart.yaml"), "--vary", "particles.spacing=0.04", "-o",
                            str(tmp_path / "s")])
    assert r.exit_code == 2 and "has no reference" in r.output
    r = runner.invoke(app, ["study", str(CASES / "taylor_green.yaml"), "--vary", "particles.spacings=0.04", "-o",
                            str(tmp_path / "s")])
    assert r.exit_code == 2 and "particles.spacings" in r.output
    r = runner.invoke(app, ["study", str(CASES / "taylor_green.yaml"), "--vary", "particles.spacing", "-o",
                            str(tmp_path / "s")])
    assert r.exit_code == 2 and "expected KEY=V1,V2" in r.output


def test_the_spin_down_reference_of_a_study_is_the_validation_measure():
    # csph study measures spin-down as tests/test_validation.py does: 3.56 % at 10 rings
    from csph.analysis.study_references import REFERENCES
    from csph.case.loader import load_case
    from csph.engine.simulation import Simulation

    case = load_case(CASES / "spin_down.yaml", ("particles.spacing=0.1",)).case
    error, label = REFERENCES["spin_down"](Simulation(case))
    assert 0.03 < error < 0.04, error
    assert label == "largest |u_theta - Bessel series| / (Omega R) over t = 0.1 to 0.8 s"


def test_the_cylinder_channel_reference_refuses_another_geometry():
    from csph.analysis.study_references import REFERENCES
    from csph.case.loader import load_case
    from csph.engine.simulation import Simulation
    from csph.errors import CsphError

    case = load_case(CASES / "cylinder_channel_oldroyd_b.yaml",
                     ("particles.spacing=0.005", "domain.max=[0.12, 0.08]", "fluid_blocks.0.max=[0.12, 0.08]",
                      "walls.2.centre=[0.06, 0.04]")).case
    with pytest.raises(CsphError, match="another geometry"):
        REFERENCES["cylinder_channel_oldroyd_b"](Simulation(case))


def test_a_study_writes_only_into_a_folder_of_its_own(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "study.csv").write_text("my own table")
    (out / "notes.txt").write_text("mine")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    r = runner.invoke(app, ["study", str(CASES / "taylor_green.yaml"), "--vary", "particles.spacing=0.1",
                            "--set", "time.max_steps=1", "-o", str(out)])
    assert r.exit_code == 2, r.output
    message = r.stderr.strip()
    assert "\n" not in message and "csph study writes only into an empty folder or one it wrote" in message
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
