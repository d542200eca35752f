"""Case files: YAML loading with locations, overrides, validation messages, checks, derived numbers."""

from __future__ import annotations

import copy
import json
import math
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from csph.case.checks import check_case, has_free_surface, holds_fluid_volume
from csph.case.derived import derive
from csph.case.loader import LoadedCase, load_case, load_case_text, parse_yaml_value
from csph.case.schema import Case, json_schema
from csph.errors import CaseError
from tests.helpers import LINE, VALID, VALID_TEXT, case_errors, dump, edit, with_

ROOT = Path(__file__).resolve().parents[1]

def errors_of(text: str, overrides=(), name="case.yaml") -> list[str]:
    with pytest.raises(CaseError) as info:
        load_case_text(text, name, overrides)
    return info.value.messages


# ---------------------------------------------------------------------------------------------
# loading


def test_valid_case_loads_frozen_with_locations(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_text(VALID_TEXT)
    loaded = load_case(p)
    assert isinstance(loaded, LoadedCase)
    assert loaded.case == Case.model_validate(VALID)
    assert loaded.source == p and loaded.overrides == ()
    assert loaded.data == VALID
    errors, warnings = check_case(loaded)
    assert errors == [] and warnings == []
    with pytest.raises(Exception):
        loaded.case.particles.spacing = 1.0  # frozen
    with pytest.raises(Exception):
        loaded.case = None  # frozen dataclass
    assert loaded.location(("particles", "spacing")) == f"{p}:{LINE['spacing']}:12"
    assert loaded.location(("particles",)) == f"{p}:{LINE['particles']}:1"
    assert loaded.location(("walls", 0, "max")) == f"{p}:{LINE['walls0.max']}:5"
    assert loaded.location(("walls", 0, "max", 1)).startswith(f"{p}:{LINE['walls0.max']}:")
    assert loaded.location(("time", "step")) == str(p)  # a default: not in the file
    assert loaded.location(("time", "step"), nearest=True) == f"{p}:{LINE['time']}:1"


def test_yaml_11_float_spellings_are_floats():
    text = edit(VALID_TEXT, "spacing: 0.05", "spacing: 5e-2")
    text = edit(text, "end: 0.5", "end: .5")
    text = edit(text, "sound_speed: 40.0", "sound_speed: 4.0E+1")
    loaded = load_case_text(text)
    assert loaded.data["particles"]["spacing"] == 0.05 and isinstance(loaded.data["particles"]["spacing"], float)
    assert loaded.data["time"]["end"] == 0.5
    assert loaded.data["equation_of_state"]["sound_speed"] == 40.0
    for spelling, value in [("1e-3", 1e-3), ("1.0e+5", 1e5), (".5", 0.5), ("-2E3", -2000.0), ("1.", 1.0), ("+.5e1", 5.0)]:
        got = parse_yaml_value(spelling)
        assert isinstance(got, float) and got == value, spelling
    assert parse_yaml_value("12") == 12 and isinstance(parse_yaml_value("12"), int)
    assert parse_yaml_value("true") is True
    assert parse_yaml_value("yes") == "yes"  # YAML 1.2: a string
    assert parse_yaml_value("[+z, -x]") == ["+z", "-x"]
    assert math.isinf(parse_yaml_value(".inf"))
    assert yaml.safe_load("x: 1e-3")["x"] == "1e-3"  # PyYAML's own loader is untouched


def test_errors_are_all_reported_with_location_path_and_value():
    text = edit(VALID_TEXT, "spacing: 0.05", "spacing: -0.05")
    text = edit(text, "density: 1000.0", "density: heavy")
    text = edit(text, "  end: 0.5", "  end: 0.5\n  ende: 1.0")
    msgs = errors_of(text)
    assert len(msgs) == 3, msgs
    assert msgs[0] == (f"case.yaml:{LINE['spacing']}:12: particles.spacing: must be greater than or equal to 1e-08; "
                       f"its range is 1e-08 <= spacing <= 1000 m (got -0.05)")
    assert msgs[1].startswith(f"case.yaml:{LINE['density']}:12: fluid.density: must be a valid number")
    assert msgs[1].endswith("(got 'heavy')")
    assert msgs[2].startswith(f"case.yaml:{LINE['end'] + 1}:3: time.ende: unknown key; did you mean 'end'? ")
    assert "expected one of: end, step, acoustic_factor" in msgs[2]


def test_malformed_yaml_gives_the_problem_mark():
    text = edit(VALID_TEXT, "  density: 1000.0", "  density: [1000.0")
    (msg,) = errors_of(text)
    assert re.match(r"case\.yaml:\d+:\d+: malformed YAML: ", msg), msg
    (msg,) = errors_of("name: a\n\tdimension: 2\n")
    assert msg.startswith("case.yaml:2:1: malformed YAML: found character '\\t'"), msg


@pytest.mark.parametrize(
    "text, expected",
    [
        ("", "case.yaml:1:1: the case file is empty"),
        ("- a\n- b\n", "case.yaml:1:1: (top level): the case must be a mapping of sections"),
        ("just a string\n", "(got 'just a string')"),
    ],
)
def test_top_level_must_be_a_mapping(text, expected):
    (msg,) = errors_of(text)
    assert expected in msg


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(CaseError, match=r"nope\.yaml: case file not found"):
        load_case(tmp_path / "nope.yaml")
    with pytest.raises(CaseError, match="is a folder"):
        load_case(tmp_path)


def test_file_name_as_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("sub").mkdir()
    Path("sub/my case.yaml").write_text(edit(VALID_TEXT, "end: 0.5", "end: -1"))
    with pytest.raises(CaseError) as info:
        load_case("sub/my case.yaml")
    assert info.value.messages[0].startswith(f"sub/my case.yaml:{LINE['end']}:8: time.end: ")


def test_duplicate_key():
    text = edit(VALID_TEXT, "  end: 0.5", "  end: 0.5\n  end: 0.7")
    (msg,) = errors_of(text)
    assert msg == f"case.yaml:{LINE['end'] + 1}:3: time.end: duplicate key (first given on line {LINE['end']})"


def test_missing_field_points_at_parent():
    text = edit(VALID_TEXT, "  kinematic_viscosity: 1.0e-6\n", "")
    (msg,) = errors_of(text)
    assert msg.startswith(f"case.yaml:{LINE['fluid']}:1: fluid.kinematic_viscosity: missing required field")
    assert "[m^2/s]" in msg  # says what is expected
    msgs = errors_of("name: a\ndimension: 2\n")
    assert {m.split(": ")[1] for m in msgs} >= {"particles", "fluid", "time", "output"}
    assert all(m.startswith("case.yaml:1:1: ") for m in msgs)


def test_wrong_types():
    text = edit(VALID_TEXT, "  sound_speed: 40.0", "  sound_speed: [40.0]")
    text = edit(text, "dimension: 2", "dimension: two")
    text = edit(text, "particles:\n  spacing: 0.05\n  smoothing_ratio: 1.3", "particles: 0.05")
    msgs = errors_of(text)
    assert any(m.startswith("case.yaml:2:12: dimension: must be 2 or 3 (got 'two')") for m in msgs), msgs
    assert any("particles: must be a mapping with keys from: spacing, smoothing_ratio (got 0.05)" in m for m in msgs)
    assert any("equation_of_state.sound_speed: must be a valid number" in m and "(got [40.0])" in m for m in msgs)


def test_union_tags_are_not_in_paths():
    text = edit(VALID_TEXT, "    max: [1.0, 1.0]", "    max: [1.0, oops]")
    (msg,) = errors_of(text)
    assert msg.startswith(f"case.yaml:{LINE['walls0.max']}:16: walls.0.max.1: must be a valid number"), msg
    assert "(got 'oops')" in msg
    text = edit(VALID_TEXT, "  - type: box", "  - type: torus")
    (msg,) = errors_of(text)
    assert msg == (f"case.yaml:{LINE['walls0']}:11: walls.0.type: unknown type; expected one of: box, plane, "
                   f"cylinder, stl, block, sphere (got 'torus')")
    text = edit(VALID_TEXT, "    open: [+y]", "    open: [+y]\n    height: 2")
    (msg,) = errors_of(text)
    assert "walls.0.height: unknown key; expected one of: slip, type, min, max, open (got 2)" in msg
    text = edit(VALID_TEXT, "    max: [1.0, 0.5]", "    max: [1.0, 0.5]\n    velocity: {type: uniform, value: [1, x]}")
    (msg,) = errors_of(text)
    assert ": fluid_blocks.0.velocity.value.1: must be a valid number" in msg


def test_box_corners_out_of_order():
    text = edit(VALID_TEXT, "    max: [1.0, 1.0]", "    max: [1.0, 0.0]")
    (msg,) = errors_of(text)
    assert msg.startswith(f"case.yaml:{LINE['walls0']}:5: walls.0: min must be below max on every axis, but on y")
    assert "(got min=[0.0, 0.0], max=[1.0, 0.0])" in msg


@pytest.mark.parametrize(
    "path, line_key",
    [
        ("particles.spacing", "spacing"),
        ("fluid.density", "density"),
        ("fluid.kinematic_viscosity", "viscosity"),
        ("equation_of_state.sound_speed", "sound_speed"),
    ],
)
@pytest.mark.parametrize("value", ["0", "-1.5e-3"])
def test_non_positive_physical_values(path, line_key, value):
    section, key = path.split(".")
    old = {"spacing": "spacing: 0.05", "density": "density: 1000.0", "viscosity": "kinematic_viscosity: 1.0e-6",
           "sound_speed": "sound_speed: 40.0"}[line_key]
    text = edit(VALID_TEXT, old, f"{key}: {value}")
    (msg,) = errors_of(text)
    assert msg.startswith(f"case.yaml:{LINE[line_key]}:")
    assert f": {path}: must be greater than " in msg and msg.endswith(f"(got {parse_yaml_value(value)!r})")


def test_inf_and_nan_are_refused():
    msgs = errors_of(edit(VALID_TEXT, "spacing: 0.05", "spacing: .inf"))
    assert "particles.spacing: must be a finite number (got inf)" in msgs[0]
    msgs = errors_of(edit(VALID_TEXT, "body_force: [0.0, -9.81]", "body_force: [.nan, -9.81]"))
    assert "body_force.0: must be a finite number (got nan)" in msgs[0]


@pytest.mark.parametrize("path, value", [
    ("particles.spacing", True),
    ("fluid.density", True),
    ("time.end", True),
    ("time.max_steps", True),                      # an integer
    ("output.checkpoints_kept", False),            # an integer with a default
    ("wall_particles.layers", True),               # an integer or 'auto'
    ("equation_of_state.background_pressure", False),
    ("walls.0.min.0", True),                       # a vector's entry
    ("body_force.1", True),
    ("reference.velocity", True),                  # a number or null
])
def test_booleans_are_not_numbers(path, value):
    (msg,) = errors_of(VALID_TEXT, [f"{path}={'true' if value else 'false'}"])
    assert msg.startswith(f"--set {path}: must be a number, not a boolean"), msg
    assert msg.endswith(f"(got {'true' if value else 'false'})")
    # in the file too, where the message gives the line
    (msg,) = errors_of(edit(VALID_TEXT, "spacing: 0.05", "spacing: true"))
    assert msg.startswith(f"case.yaml:{LINE['spacing']}:12: particles.spacing: must be a number, not a boolean")


def test_every_numeric_field_of_the_schema_refuses_booleans():
    """No field is a bare float or int, which pydantic would fill from true and false."""
    import typing

    from pydantic import BaseModel

    import csph.case.schema as schema

    def refuses(metadata) -> bool:
        return any(getattr(m, "func", None) is schema._not_a_boolean for m in metadata)

    def bare(ann) -> bool:
        """Whether a float or int inside the annotation lacks the boolean check."""
        if ann in (float, int):
            return True
        if typing.get_origin(ann) is typing.Annotated:
            inner, *metadata = typing.get_args(ann)
            return not refuses(metadata) if inner in (float, int) else bare(inner)
        return any(bare(a) for a in typing.get_args(ann))

    from csph.physics.models import MODELS

    numeric = 0
    sections = [*vars(schema).values(), *(v for m in MODELS for v in vars(m).values())]
    for model in sections:
        if isinstance(model, type) and issubclass(model, BaseModel) and model.__module__ in (
                schema.__name__, *(m.__name__ for m in MODELS)):
            for name, field in model.model_fields.items():
                # pydantic moves the metadata of a field's own Annotated type into the field
                if field.annotation in (float, int):
                    numeric += 1
                    assert refuses(field.metadata), (model.__name__, name)
                else:
                    assert not bare(field.annotation), (model.__name__, name, field.annotation)
    assert numeric > 30  # the bare numbers; the rest sit in optional, list and union types


@pytest.mark.parametrize("override, expected", [
    ("fluid.density=1e308", "fluid.density: must be less than or equal to 100000; its range is "
                            "0.001 <= density <= 100000 kg/m^3 (got 1e+308)"),
    ("equation_of_state.sound_speed=1e200", "equation_of_state.sound_speed: must be less than or equal to 100000; "
                                            "its range is 0 < sound_speed <= 100000 m/s (got 1e+200)"),
    ("time.end=1e300", "time.end: must be less than or equal to 1e+06; its range is 0 < end <= 1e+06 s (got 1e+300)"),
    ("body_force=[0, -1e30]", "body_force: the body force's magnitude 1e+30 m/s^2 is outside the physical range 0 "
                              "to 100000 m/s^2"),
    ("particles.spacing=1e-300", "particles.spacing: must be greater than or equal to 1e-08; its range is "
                                 "1e-08 <= spacing <= 1000 m"),
    ("fluid.kinematic_viscosity=1e100", "its range is 1e-09 <= kinematic_viscosity <= 1e+09 m^2/s"),
])
def test_absurd_magnitudes_are_refused_with_the_range(override, expected):
    (msg,) = errors_of(VALID_TEXT, [override])
    assert msg.startswith(f"--set {override.split('=')[0]}: ")
    assert expected in msg, msg


def test_a_run_of_more_than_1e12_steps_is_refused_naming_the_count():
    # c = 1e5 m/s at h = 0.065 m: dt = 0.25 h / (c + U) = 1.6e-7 s, so 1e6 s take 6.2e12 steps
    data = with_("equation_of_state.sound_speed", 1.0e5)
    data["time"]["end"] = 1.0e6
    (msg,) = case_errors(data)
    assert msg.startswith(f"case.yaml:{LINE['end']}:")
    assert "time.end: reaching time.end = 1000000 s takes about 6.15e+12 steps of dt = 1.625e-07 s" in msg, msg
    assert "more than the 1e12 steps csph runs" in msg and "time.max_steps" in msg
    data["time"]["max_steps"] = 1000  # stopping early is a run csph can do
    assert case_errors(data) == []
    data["time"]["end"] = 1.0e5  # 6.2e11 steps
    del data["time"]["max_steps"]
    assert case_errors(data) == []


# a classic 'billion laughs': nine lines that expand to 9^9 = 387 million strings
ALIAS_BOMB = "".join(
    f"{k}: &{k} [{', '.join([f'*{prev}'] * 9) if prev else ', '.join(['lol'] * 9)}]\n"
    for k, prev in zip("abcdefghi", [None, *"abcdefgh"])
)


def test_a_yaml_alias_bomb_is_refused_quickly_and_in_bounded_memory(tmp_path):
    import time
    import tracemalloc

    text = VALID_TEXT + ALIAS_BOMB
    tracemalloc.start()
    t0 = time.perf_counter()
    msgs = errors_of(text)
    elapsed = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert elapsed < 0.2 and peak < 5e6, (elapsed, peak)
    (msg,) = msgs
    assert msg.startswith(f"case.yaml:{VALID_TEXT.count(chr(10)) + 9}:1: i: the YAML's aliases (*name) expand to "), msg
    assert "more than the 100,000 a case may hold" in msg
    # the same through --set, and through the command line: exit 2, one paragraph, no traceback
    bomb_value = "[" + ", ".join(f"&{k} [{', '.join([f'*{p}'] * 9) if p else '1, 1, 1, 1, 1, 1, 1, 1, 1'}]"
                                 for k, p in zip("abcdefg", [None, *"abcdef"])) + "]"
    t0 = time.perf_counter()
    (msg,) = errors_of(VALID_TEXT, [f"description={bomb_value}"])
    assert time.perf_counter() - t0 < 0.2
    assert msg.startswith("--set description: the YAML's aliases (*name) expand to "), msg
    from typer.testing import CliRunner

    from csph.cli import app

    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert result.output.count("\n") == 1 and "aliases" in result.output


def test_yaml_nested_too_deeply_is_refused():
    (msg,) = errors_of(VALID_TEXT + "description: " + "[" * 60 + "]" * 60 + "\n")
    assert msg.startswith(f"case.yaml:{VALID_TEXT.count(chr(10)) + 1}:")
    assert "lists and mappings nest more than 50 levels deep here" in msg, msg
    # deeper than Python's recursion: PyYAML's own reader gives up
    (msg,) = errors_of(VALID_TEXT + "description: " + "[" * 700 + "]" * 700 + "\n")
    assert "nests lists and mappings too deeply" in msg, msg
    (msg,) = errors_of(VALID_TEXT, ["description=" + "[" * 700 + "]" * 700])
    assert msg.startswith("--set description: ") and "too deeply" in msg, msg


# ---------------------------------------------------------------------------------------------
# --set overrides


def test_overrides_apply_before_validation():
    loaded = load_case_text(
        VALID_TEXT,
        overrides=["time.end=1.5", "particles.spacing=1e-2", "walls.0.open=[+y, -x]", "reference.velocity=2",
                   "time.step=null"],
    )
    c = loaded.case
    assert c.time.end == 1.5 and c.particles.spacing == 0.01 and c.walls[0].open == ["+y", "-x"]
    assert c.reference.velocity == 2.0 and c.time.step is None
    assert loaded.overrides[0] == "time.end=1.5"
    assert loaded.location(("time", "end")) == "--set time.end"
    assert loaded.location(("walls", 0, "open", 1)) == "--set walls.0.open"
    assert loaded.location(("walls", 0, "min")) == f"case.yaml:{LINE['walls0'] + 1}:5"  # at its key
    assert loaded.data["time"]["end"] == 1.5


def test_override_errors():
    msgs = errors_of(VALID_TEXT, ["time.end=-1"])
    assert msgs == ["--set time.end: must be greater than 0; its range is 0 < end <= 1e+06 s (got -1)"]
    (msg,) = errors_of(VALID_TEXT, ["time.ende=1"])
    assert msg.startswith("--set time.ende: no key 'ende' in time; did you mean 'end'? expected one of: end, step,")
    (msg,) = errors_of(VALID_TEXT, ["walls.3.min=[0, 0]"])
    assert msg == "--set walls.3.min: walls has 1 entries, so index 3 does not exist (valid: 0..0)"
    (msg,) = errors_of(VALID_TEXT, ["walls.0.radius=1"])
    assert msg == "--set walls.0.radius: no key 'radius' in walls.0; expected one of: slip, type, min, max, open"
    (msg,) = errors_of(VALID_TEXT, ["time.end.x=1"])
    assert msg == "--set time.end.x: time.end is a single value; it has no key 'x'"
    (msg,) = errors_of(VALID_TEXT, ["time.end"])
    assert "expected dotted.path=value" in msg
    (msg,) = errors_of(VALID_TEXT, ["time.end=[1,"])
    assert msg.startswith("--set time.end: malformed YAML value")
    (msg,) = errors_of(VALID_TEXT, ["particles={spacing: 0.05, ratio: 2}"])
    assert msg.startswith("--set particles: particles.ratio: unknown key")
    # several bad overrides: all reported
    assert len(errors_of(VALID_TEXT, ["time.x=1", "fluid.y=2"])) == 2


# ---------------------------------------------------------------------------------------------
# resolved case


def test_resolved_yaml_round_trips():
    loaded = load_case_text(VALID_TEXT, "cases/tank.yaml", ["time.end=0.25", "walls.0.open=[+y]"])
    text = loaded.resolved_yaml()
    assert text.startswith("# Resolved case written by csph ")
    assert "from cases/tank.yaml" in text.splitlines()[0]
    assert text.splitlines()[1] == "# overrides: --set time.end=0.25 --set walls.0.open=[+y]"
    again = load_case_text(text, "resolved.yaml")
    assert again.case == loaded.case
    assert "acoustic_factor: 0.25" in text  # defaults are written out
    # tricky values survive
    tricky = with_("time.step", 1.0e-5)
    tricky["description"] = "yes: no # not a comment"
    tricky["name"] = "1e3"  # a string that YAML 1.2 would read as a number unless quoted
    tricky["fluid_blocks"][0]["velocity"] = {"type": "linear", "gradient": [[0, 1e-3], [0, 0]]}
    loaded = load_case_text(yaml.safe_dump(tricky).replace("name: 1e3", "name: '1e3'"))
    assert loaded.case.name == "1e3"
    assert load_case_text(loaded.resolved_yaml()).case == loaded.case


# ---------------------------------------------------------------------------------------------
# checks


def test_vectors_must_match_dimension():
    errs = case_errors(with_("body_force", [0.0, 0.0, -9.81]))
    assert len(errs) == 1
    assert re.match(r"case\.yaml:\d+:\d+: body_force: has 3 entries but the case is 2D", errs[0]), errs
    assert "(got [0.0, 0.0, -9.81])" in errs[0]
    data = with_("walls.0.open", ["+z"])
    (err,) = case_errors(data)
    assert "walls.0.open.0: face +z does not exist in 2D; expected one of: -x, +x, -y, +y (got '+z')" in err
    data = copy.deepcopy(VALID)
    data["fluid_blocks"][0]["velocity"] = {"type": "linear", "gradient": [[0, 1, 0], [0, 0]], "value": [0, 0]}
    errs = case_errors(data)
    assert any("fluid_blocks.0.velocity.gradient.0: has 3 entries" in e for e in errs), errs
    data["fluid_blocks"][0]["velocity"]["gradient"] = [[0, 1]]
    errs = case_errors(data)
    assert any("fluid_blocks.0.velocity.gradient: has 1 rows" in e for e in errs), errs


def test_fluid_outside_container():
    data = with_("fluid_blocks.0", {"min": [2.0, 0.0], "max": [3.0, 0.5]})
    (err,) = case_errors(data)
    assert re.match(r"case\.yaml:\d+:\d+: fluid_blocks\.0: fluid outside its container: the block "
                    r"\[\[2\.0, 0\.0\], \[3\.0, 0\.5\]\] is inside no box wall", err), err


def test_fluid_overlapping_wall():
    text = edit(VALID_TEXT, "    max: [1.0, 0.5]", "    max: [1.2, 0.5]")
    errs = check_case(load_case_text(text))[0]
    assert len(errs) == 1
    assert errs[0].startswith(f"case.yaml:{LINE['block0.max']}:5: fluid_blocks.0.max: fluid overlapping wall walls.0 "
                              "(face +x at x = 1): the block ends at x = 1.2, past the wall surface; "
                              "set fluid_blocks.0.max.0 <= 1")
    assert errs[0].endswith("(got [1.2, 0.5])")


def test_fluid_through_open_face_and_touching_walls_is_fine():
    assert case_errors(with_("fluid_blocks.0.max", [1.0, 1.5])) == []  # above the open top
    assert case_errors(with_("fluid_blocks.0", {"min": [0.0, 0.0], "max": [1.0, 1.0]})) == []


def test_plane_walls():
    data = copy.deepcopy(VALID)
    data["walls"] = [{"type": "plane", "point": [0.0, 0.0], "normal": [0, 1]}]
    assert case_errors(data) == []
    data["fluid_blocks"][0]["min"] = [0.0, -0.2]
    (err,) = case_errors(data)
    assert "fluid_blocks.0.min: fluid overlapping wall walls.0 (plane y = 0)" in err and "y >= 0" in err
    data["walls"][0]["normal"] = [0, -1]
    data["fluid_blocks"][0] = {"min": [0.0, 0.5], "max": [1.0, 1.0]}
    (err,) = case_errors(data)
    assert "fluid outside its container" in err and "lies behind plane wall walls.0" in err
    data["walls"][0]["normal"] = [0.5, 0.5]
    (err,) = case_errors(data)
    assert "walls.0.normal: normal must be a unit vector along one axis" in err and "(got [0.5, 0.5])" in err


def test_domain_and_periodic_axes():
    data = copy.deepcopy(VALID)
    data["domain"] = {"min": [0.0, 0.0], "max": [1.0, 1.0], "periodic": [True, False]}
    (err,) = case_errors(data)
    assert "walls.0.open: a wall across a periodic axis: the box closes -x, +x but x is periodic" in err
    assert "add -x, +x to walls.0.open" in err
    data["walls"][0]["open"] = ["+y", "-x", "+x"]
    assert case_errors(data) == []
    data["domain"]["max"] = [0.8, 1.0]
    errs = case_errors(data)
    assert any("fluid_blocks.0.max: fluid outside the domain: on x the block ends at 1" in e for e in errs), errs
    data = copy.deepcopy(VALID)
    data["walls"] = [{"type": "plane", "point": [0.0, 0.0], "normal": [1, 0]}]
    data["domain"] = {"min": [0.0, 0.0], "max": [1.0, 1.0], "periodic": [True, False]}
    (err,) = case_errors(data)
    assert "walls.0.normal: a wall across a periodic axis" in err


def test_short_periodic_axis_is_a_case_error():
    """A periodic axis needs three neighbour-search cells (3 x 2.2 h); shorter ones are refused up front."""
    data = copy.deepcopy(VALID)
    data["walls"][0]["open"] = ["+y", "-x", "+x"]
    data["domain"] = {"min": [0.0, 0.0], "max": [0.4, 1.0], "periodic": [True, False]}
    data["fluid_blocks"][0]["max"] = [0.4, 0.5]
    (err,) = case_errors(data)
    # h = 1.3 x 0.05 = 0.065 m, three radii 3 x 2.2 h = 0.429 m
    assert "domain.max: periodic axis x is 0.4 m long, shorter than three neighbour-search radii" in err, err
    assert "at least 0.429 m long along x" in err
    data["domain"]["max"] = [0.43, 1.0]
    data["fluid_blocks"][0]["max"] = [0.43, 0.5]
    assert case_errors(data) == []


def test_overlapping_fluid_blocks():
    data = copy.deepcopy(VALID)
    data["fluid_blocks"].append({"min": [0.5, 0.25], "max": [1.0, 0.75]})
    (err,) = case_errors(data)
    assert "fluid_blocks.1: fluid blocks 0 and 1 overlap" in err
    data["fluid_blocks"][1] = {"min": [0.0, 0.5], "max": [1.0, 0.75]}  # touching is fine
    assert case_errors(data) == []


def test_fixed_step_above_limits():
    # h = 0.065 m, c = 40 m/s: acoustic 0.25 h / c = 4.0625e-4 s binds
    text = edit(VALID_TEXT, "  end: 0.5", "  end: 0.5\n  step: 1.0e-3")
    errs = check_case(load_case_text(text))[0]
    assert len(errs) == 1
    err = errs[0]
    assert err.startswith(f"case.yaml:{LINE['end'] + 1}:9: time.step: fixed time step 0.001 s is above the "
                          "stability limit 0.0004063 s set by the acoustic limit")
    assert "acoustic 0.25 h/c = 0.0004063 s (binding)" in err
    assert "viscous 0.125 h^2/nu = " in err and "force 0.25 sqrt(h/|g|) = " in err
    assert "remove time.step to use the adaptive step, or set time.step <= 0.000406" in err
    assert err.endswith("(got 0.001)")
    assert check_case(load_case_text(text, overrides=["time.step=4e-4"]))[0] == []
    (err,) = check_case(load_case_text(text, overrides=["time.step=5e-4"]))[0]
    assert err.startswith("--set time.step: fixed time step")


def test_mach_warning():
    loaded = load_case_text(VALID_TEXT, overrides=["equation_of_state.sound_speed=10"])
    errors, warnings = check_case(loaded)
    assert errors == []
    (w,) = warnings
    d = derive(loaded.case)
    assert d.mach == pytest.approx(math.sqrt(2 * 9.81 * 0.5) / 10)
    assert w.startswith("--set equation_of_state.sound_speed: Mach number U/c = 0.313 is above 0.1")
    assert f"density errors of about Ma^2 = {100 * d.mach ** 2:.2g}%" in w
    # reference velocity from the case wins
    errors, warnings = check_case(load_case_text(VALID_TEXT, overrides=["reference.velocity=3"]))
    assert warnings == []
    errors, warnings = check_case(load_case_text(VALID_TEXT, overrides=["reference.velocity=5"]))
    assert len(warnings) == 1 and "(U = 5 m/s from reference.velocity)" in warnings[0]


def test_quadratic_eos_free_surface_warning():
    loaded = load_case_text(VALID_TEXT, overrides=["equation_of_state.form=quadratic"])
    assert has_free_surface(loaded.case)
    (w,) = check_case(loaded)[1]
    assert "equation_of_state.form: the quadratic equation of state carries a background pressure" in w
    assert "c^2 rho0/2 = 8e+05 Pa" in w and "form: linear or form: tait" in w
    # a closed box full of fluid has no free surface
    data = with_("walls.0.open", [])
    data["fluid_blocks"][0]["max"] = [1.0, 1.0]
    data["equation_of_state"]["form"] = "quadratic"
    data["equation_of_state"]["sound_speed"] = 100.0
    loaded = load_case_text(dump(data))
    assert not has_free_surface(loaded.case)
    assert check_case(loaded) == ([], [])
    # a periodic channel between two plane walls neither
    data = copy.deepcopy(data)
    data["walls"] = [{"type": "plane", "point": [0.0, 0.0], "normal": [0, 1]},
                     {"type": "plane", "point": [0.0, 1.0], "normal": [0, -1]}]
    data["domain"] = {"min": [0.0, 0.0], "max": [1.0, 1.0], "periodic": [True, False]}
    assert not has_free_surface(load_case_text(dump(data)).case)


def test_morris_viscosity_at_a_free_surface_at_low_reynolds_number_warns():
    # the tank's free surface at Re = U L / nu = 3.1 x 0.5 / 1 (U = sqrt(2 g H), L the block's height)
    slow = ["fluid.kinematic_viscosity=1.0"]
    (w,) = check_case(load_case_text(VALID_TEXT, overrides=slow))[1]
    assert w.startswith("case.yaml:") and "scheme.viscous_form: the Laplacian (morris) viscosity" in w
    assert "use scheme.viscous_form: split" in w
    for form in ("split", "stress"):
        assert check_case(load_case_text(VALID_TEXT, overrides=slow + [f"scheme.viscous_form={form}"]))[1] == []
    # the same viscosity at a high Reynolds number, or without a free surface, does not warn
    assert check_case(load_case_text(VALID_TEXT))[1] == []
    data = with_("walls.0.open", [])
    data["fluid_blocks"][0]["max"] = [1.0, 1.0]
    data["fluid"]["kinematic_viscosity"] = 1.0
    data["equation_of_state"]["sound_speed"] = 100.0
    assert check_case(load_case_text(dump(data)))[1] == []
    # a viscoelastic fluid counts only its solvent share: beta0 = 0.01 puts Re_solvent above 10
    ve = slow + ["fluid.model=oldroyd_b", "fluid.solvent_ratio=0.01",
                 "fluid.modes=[{relaxation_time: 0.01, share: 1.0}]"]
    re = derive(load_case_text(VALID_TEXT, overrides=ve).case).reynolds
    assert re / 0.01 > 10 and re < 10
    assert not any("morris" in w for w in check_case(load_case_text(VALID_TEXT, overrides=ve))[1])
    # an inlet's jet is a free surface
    assert has_free_surface(load_case_text((ROOT / "cases" / "jet_2d.yaml").read_text()).case)


# ---------------------------------------------------------------------------------------------
# derived numbers


def test_derived_numbers():
    d = derive(Case.model_validate(VALID))
    assert d.dim == 2 and d.d0 == 0.05
    assert d.h == pytest.approx(0.065) and d.support_radius == pytest.approx(0.13)
    assert d.dt_acoustic == pytest.approx(0.25 * 0.065 / 40)
    assert d.dt_viscous == pytest.approx(0.125 * 0.065**2 / 1e-6)
    assert d.dt_force == pytest.approx(0.25 * math.sqrt(0.065 / 9.81))
    assert d.dt_binding == "acoustic" and d.dt_limit == d.dt_acoustic
    u = math.sqrt(2 * 9.81 * 0.5)
    assert d.reference_velocity == pytest.approx(u)
    assert d.reference_length == pytest.approx(0.5)
    assert d.dt == pytest.approx(0.25 * 0.065 / (40 + u)) and not d.dt_fixed
    assert d.reynolds == pytest.approx(u * 0.5 / 1e-6)
    assert d.mach == pytest.approx(u / 40)
    assert d.estimated_steps == math.ceil(0.5 / d.dt)
    assert d.estimated_fluid_particles == 20 * 10

    data = with_("time.step", 1e-4)
    data["body_force"] = None
    data["fluid_blocks"][0]["velocity"] = {"type": "linear", "gradient": [[0, 2.0], [0, 0]], "origin": [0, 0]}
    data["time"]["max_steps"] = 100
    d = derive(Case.model_validate(data))
    assert d.dt_force is None and "force" not in d.limits
    assert d.dt == 1e-4 and d.dt_fixed and d.estimated_steps == 100
    assert d.reference_velocity == pytest.approx(1.0)  # 2.0 * y at y = 0.5
    assert d.reference_velocity_source == "largest initial speed"


# ---------------------------------------------------------------------------------------------
# property: out-of-range numbers are always a CaseError

POSITIVE_FIELDS = [
    "particles.spacing",
    "fluid.density",
    "fluid.kinematic_viscosity",
    "equation_of_state.sound_speed",
    "time.end",
    "output.every",
]

bad_numbers = st.one_of(
    st.floats(max_value=0.0, allow_nan=False),
    st.integers(max_value=0),
    st.just(float("nan")),
    st.just(float("inf")),
    st.just(float("-inf")),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(POSITIVE_FIELDS), value=bad_numbers, via_set=st.booleans())
def test_out_of_range_positive_fields_always_case_error(field, value, via_set):
    if via_set:
        text, overrides = dump(VALID), [f"{field}={yaml.safe_dump(value).splitlines()[0]}"]
    else:
        text, overrides = dump(with_(field, value)), []
    with pytest.raises(CaseError) as info:
        load_case_text(text, "case.yaml", overrides)
    msgs = info.value.messages
    assert len(msgs) == 1 and f"{field}: must be" in msgs[0], msgs


@settings(max_examples=60, deadline=None)
@given(field=st.sampled_from(POSITIVE_FIELDS + ["particles.smoothing_ratio", "time.acoustic_factor"]),
       value=st.one_of(st.floats(allow_nan=True), st.integers(), st.text(max_size=5), st.none(), st.booleans(),
                       st.lists(st.floats(allow_nan=False), max_size=3)))
def test_any_value_gives_case_or_case_error(field, value):
    """Whatever the value, loading and checking never raise anything but CaseError."""
    try:
        loaded = load_case_text(dump(with_(field, value)))
    except CaseError:
        return
    check_case(loaded)
    derive(loaded.case)


# ---------------------------------------------------------------------------------------------
# schema and reference doc


def _shipped_cases() -> list[Path]:
    return sorted((ROOT / "cases").glob("*.yaml"))


def test_json_schema_validates_cases():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json_schema()
    jsonschema.Draft7Validator.check_schema(schema)
    validator = jsonschema.Draft7Validator(schema)
    validator.validate(VALID)
    validator.validate(load_case_text(VALID_TEXT).data)
    for path in _shipped_cases():
        validator.validate(load_case(path).data)
    assert not validator.is_valid(with_("particles.spacing", -1.0))
    assert not validator.is_valid(with_("walls.0.type", "cylinder"))
    json.dumps(schema)


@pytest.mark.parametrize("path", _shipped_cases(), ids=lambda p: p.name)
def test_shipped_cases_are_valid(path):
    loaded = load_case(path)
    errors, _ = check_case(loaded)
    assert errors == []
    assert load_case_text(loaded.resolved_yaml()).case == loaded.case


def test_case_reference_entry_point_writes_and_checks(tmp_path, capsys):
    from csph.case.reference import main

    assert main(["--check", str(ROOT / "docs" / "case-reference.md")]) == 0
    target = tmp_path / "case-reference.md"
    assert main(["--check", str(target)]) == 1
    assert main([str(target)]) == 0 and main(["--check", str(target)]) == 0
    assert "out of date" in capsys.readouterr().err


def test_case_reference_doc_is_up_to_date():
    from csph.case.reference import EXAMPLE, render_reference

    doc = (ROOT / "docs" / "case-reference.md").read_text(encoding="utf-8")
    assert doc == render_reference(), "run: python -m csph.case.reference"
    assert check_case(load_case_text(EXAMPLE)) == ([], [])
    # every field of every section is documented
    from pydantic import BaseModel

    import csph.case.schema as schema

    for model in vars(schema).values():
        if isinstance(model, type) and issubclass(model, BaseModel) and model is not schema.Section:
            if model.__module__ == schema.__name__:
                for name in model.model_fields:
                    assert f"| `{name}` |" in doc, (model.__name__, name)


VISCOELASTIC = {"model": "xpp", "density": 1000.0, "kinematic_viscosity": 0.01, "solvent_ratio": 0.3,
                "modes": [{"relaxation_time": 0.01, "share": 1.0, "stretch_ratio": 0.5, "arms": 2, "anisotropy": 0.1}]}


def test_viscoelastic_fluid_checks():
    data = copy.deepcopy(VALID)
    data["fluid"] = copy.deepcopy(VISCOELASTIC)
    assert case_errors(data) == []
    # XPP parameters on an Oldroyd-B fluid
    data["fluid"]["model"] = "oldroyd_b"
    errs = case_errors(data)
    assert any("fluid.modes.0.stretch_ratio: stretch_ratio is an XPP parameter but fluid.model is oldroyd_b" in e
               for e in errs), errs
    # viscoelastic parameters on a Newtonian fluid
    data["fluid"]["model"] = "newtonian"
    errs = case_errors(data)
    assert any("fluid.solvent_ratio: solvent_ratio is a viscoelastic parameter" in e for e in errs), errs
    # shares must sum to 1; share or modulus, not both
    data["fluid"] = copy.deepcopy(VISCOELASTIC)
    data["fluid"]["modes"].append(dict(data["fluid"]["modes"][0], relaxation_time=0.1, share=0.5))
    (err,) = case_errors(data)
    assert "fluid.modes: the modes' shares of the polymer viscosity sum to 1.5, not 1" in err
    data["fluid"]["modes"][1]["modulus"] = 10.0
    (err,) = case_errors(data)
    assert "fluid.modes.1: give exactly one of share" in err
    # moduli must give the polymer viscosity: (1 - 0.3) 1000 0.01 = 7 Pa s
    data["fluid"]["modes"] = [dict(VISCOELASTIC["modes"][0], share=None, modulus=500.0)]
    (err,) = case_errors(data)
    assert "sum(G0 lambda0b) = 5 Pa s, but (1 - solvent_ratio) density kinematic_viscosity = 7 Pa s" in err
    data["fluid"]["modes"][0]["modulus"] = 700.0
    assert case_errors(data) == []


@pytest.mark.parametrize("field,value,expected", [
    (("solvent_ratio",), 1.0, "less than 1"),
    (("solvent_ratio",), -0.1, "greater than or equal to 0"),
    (("modes", 0, "relaxation_time"), 0.0, "greater than 0"),
    (("modes", 0, "arms"), -2, "greater than or equal to 1"),
    (("modes", 0, "arms"), 0.5, "greater than or equal to 1; its range is 1 <= arms <= 100"),
    (("modes", 0, "arms"), 1e300, "less than or equal to 100; its range is 1 <= arms <= 100"),
    (("modes", 0, "arms"), True, "must be a number, not a boolean"),
    (("modes", 0, "anisotropy"), 1.5, "less than or equal to 1"),
    (("modes", 0, "stretch_ratio"), 2.0, "less than or equal to 1"),
])
def test_viscoelastic_parameter_ranges(field, value, expected):
    data = copy.deepcopy(VALID)
    data["fluid"] = copy.deepcopy(VISCOELASTIC)
    node = data["fluid"]
    for key in field[:-1]:
        node = node[key]
    node[field[-1]] = value
    errs = case_errors(data)
    path = "fluid." + ".".join(str(k) for k in field)
    assert any(path in e and expected in e for e in errs), errs


def test_a_held_fluid_volume_needs_a_confined_flow():
    # the valid case's fluid block is a column with air above it
    assert not holds_fluid_volume(load_case_text(VALID_TEXT).case)  # auto: free
    (e,) = case_errors(VALID, ["scheme.fluid_volume=held"])
    assert "scheme.fluid_volume: a held fluid volume needs a confined flow" in e and "(got 'held')" in e
    assert "use fluid_volume: auto or free" in e
    # a closed box full of fluid holds it under auto; a wall that moves leaves it free unless asked
    data = with_("walls.0.open", [])
    data["fluid_blocks"][0]["max"] = [1.0, 1.0]
    assert holds_fluid_volume(load_case_text(dump(data)).case)
    assert not holds_fluid_volume(load_case_text(dump(data), overrides=["scheme.fluid_volume=free"]).case)
    couette = load_case(ROOT / "cases" / "couette_moving_wall.yaml").case
    assert not holds_fluid_volume(couette)
    assert holds_fluid_volume(couette.model_copy(update={"scheme": couette.scheme.model_copy(
        update={"fluid_volume": "held"})}))


def test_quadratic_eos_with_xpp_is_a_warning():
    from csph.case.checks import check_case

    data = copy.deepcopy(VALID)
    data["fluid"] = copy.deepcopy(VISCOELASTIC)
    data["walls"] = [{"type": "box", "min": [0.0, 0.0], "max": [1.0, 1.0]}]  # closed: no free-surface warning
    data["equation_of_state"]["form"] = "quadratic"
    errors, warnings = check_case(load_case_text(dump(data), "case.yaml", ()))
    assert errors == [] and any("cannot balance the XPP model's normal-stress differences" in w for w in warnings)


@pytest.mark.parametrize("name,mode,detects", [
    ("cylinder_channel_oldroyd_b.yaml", "auto", False),   # fluid fills the walls and the periodic sides
    ("taylor_green.yaml", "auto", False),                 # periodic on every side
    ("jet_2d.yaml", "auto", True),                        # an inlet's jet
    ("cylinder_channel_oldroyd_b.yaml", "divergence", True),
    ("jet_2d.yaml", "none", False),
])
def test_shifting_leaves_truncated_supports_alone_only_where_the_case_has_a_free_surface(name, mode, detects):
    from csph.engine.options import options_from_case

    case = load_case(ROOT / "cases" / name, [f"scheme.particle_shifting.free_surface={mode}"]).case
    assert options_from_case(case).shifting_surface_divergence == (case.dimension - 0.5 if detects else -math.inf)
