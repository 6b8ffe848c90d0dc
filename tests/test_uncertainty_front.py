"""The language of geometric uncertainty (docs/uncertainty.md): `uncertain`, `sensor` and
`object ... param twist` parse, print back, check into SI values, and every inconsistent
declaration gets a located error that says what is wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from itasc_dsl.errors import SpecErrors
from itasc_dsl.front.check import check
from itasc_dsl.front.fmt import format_spec
from itasc_dsl.front.parser import parse, read_source, source_from_bytes

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ["conveyor_grasp.itasc", "conveyor_estimated.itasc", "range_locate.itasc"]

HEAD = """task t
object cup at [0.6, 0.1, 0.2] m
frame cam on world at [0.5, 0, 1] m rpy [180, 0, 0] deg
frame on_cup on cup
"""
UNCERTAIN = """uncertain cup: x, y {
    prior [0.6, 0.1] m sigma 2 cm
    motion constant_velocity drift 5 mm/s
    velocity [0, 0] m/s sigma 3 cm/s
}
"""
CAMERA = "sensor camera: pose of cup in cam noise 2 mm rate 30 Hz latency 50 ms\n"


def _check(text: str):
    source = source_from_bytes(text.encode(), "t.itasc", ROOT / "t.itasc")
    return check(parse(source), source)[0]


def _errors(text: str) -> list[tuple[int, str]]:
    with pytest.raises(SpecErrors) as e:
        _check(text)
    return [(d.span.line, d.message) for d in e.value.diagnostics if d.severity == "error"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_print_back_unchanged(name):
    path = ROOT / "examples" / "specs" / name
    source = read_source(path)
    text = format_spec(parse(source), source)
    assert text == source.text


def test_values_are_si_and_in_declaration_order():
    p = _check(HEAD + UNCERTAIN + CAMERA)
    x, y = p.uncertain
    assert (x.name, y.name) == ("cup.x", "cup.y")
    assert (x.prior, y.prior, x.sigma) == (0.6, 0.1, 0.02)
    assert (x.motion, x.drift, x.velocity_sigma) == ("constant_velocity", 0.005, 0.03)
    (s,) = p.sensors
    assert (s.kind, s.object, s.frame, s.noise, s.rate, s.latency) == (
        "pose", "cup", "cam", (0.002,) * 3, 30.0, 0.05)
    assert p.np == 0  # the coordinates are the estimator's state, not parameters


def test_a_twist_is_a_parameter_beside_the_pose():
    p = _check("task t\nobject cup param twist at [0.6, 0.1, 0.2] m\n")
    assert [(q.name, q.size) for q in p.parameters] == [("cup.pose", 7), ("cup.twist", 6)]
    assert p.objects[0].twist == "cup.twist"


BAD = [
    # (the spec's text after HEAD, the line of the error, words of its message)
    ("uncertain mug: x { prior 0.6 m sigma 1 cm }\n", 5, "unknown object `mug`"),
    ("uncertain cam: x { prior 0.6 m sigma 1 cm }\n", 5, "`cam` is a frame, not an object"),
    ("uncertain cup: x, w { prior [0.6, 0] m sigma 1 cm }\n", 5, "`w` is not an uncertainty"),
    ("uncertain cup: x, x { prior [0.6, 0.6] m sigma 1 cm }\n", 5, "listed twice"),
    ("uncertain cup: x, y { prior [0.6, 0.1, 0.2] m sigma 1 cm }\n", 5,
     "must have 2 values, got 3"),
    ("uncertain cup: x { prior 30 deg sigma 1 cm }\n", 5, "must be a length (m), not an angle"),
    ("uncertain cup: x { prior 0.6 m sigma 0 m }\n", 5, "must be positive"),
    ("uncertain cup: x { sigma }\n", 5, "unexpected"),
    ("uncertain cup: x { motion constant_position }\n", 5, "needs `prior MEAN sigma SIGMA`"),
    ("uncertain cup: x { prior 0.6 m sigma 1 cm\n motion linear }\n", 6,
     "unknown motion model `linear`"),
    ("uncertain cup: x { prior 0.6 m sigma 1 cm\n motion constant_velocity }\n", 6,
     "needs the velocity's prior"),
    ("uncertain cup: x { prior 0.6 m sigma 1 cm\n motion constant_velocity drift 1 mm\n"
     " velocity 0 m/s sigma 1 cm/s }\n", 6, "must be a velocity (m/s), not a length"),
    ("uncertain cup: x { prior 0.6 m sigma 1 cm\n velocity 0 m/s sigma 1 cm/s }\n", 6,
     "belongs to a `motion constant_velocity` model"),
    ("uncertain cup: x { prior 0.6 m sigma 1 cm\n prior 0.5 m sigma 1 cm }\n", 6,
     "`prior` is given twice"),
    ("uncertain cup: x { prior 0.6 m sigma 1 cm }\nuncertain cup: y { prior 0 m sigma 1 cm }\n",
     6, "two `uncertain` blocks"),
]


@pytest.mark.parametrize("text, line, words", BAD, ids=[w for _t, _l, w in BAD])
def test_inconsistent_uncertain_blocks(text, line, words):
    errors = _errors(HEAD + text)
    assert any(ln == line and words in msg for ln, msg in errors), errors


SENSOR_BAD = [
    ("sensor s: camera of cup noise 1 mm rate 30 Hz\n", "unknown sensor kind `camera`"),
    ("sensor s: pose of mug noise 1 mm rate 30 Hz\n", "unknown object `mug`"),
    ("sensor s: pose of cup in nowhere noise 1 mm rate 30 Hz\n", "unknown frame `nowhere`"),
    ("sensor s: pose of cup in on_cup noise 1 mm rate 30 Hz\n", "the object this sensor"),
    ("sensor s: pose of cup in cam rate 30 Hz\n", "needs `noise`"),
    ("sensor s: pose of cup in cam noise 1 mm\n", "needs `rate`"),
    ("sensor s: pose of cup in cam noise 1 mm rate 30 m\n", "must be a rate (1/s)"),
    ("sensor s: pose of cup in cam noise 1 deg rate 30 Hz\n", "must be a length (m)"),
    ("sensor s: pose of cup in cam noise [1, 2] mm rate 30 Hz\n", "must have 3 values"),
    ("sensor s: pose of cup in cam noise 1 mm rate 30 Hz latency 2 s\n",
     "beyond the estimator's reach"),
    ("sensor s: pose of cup in cam noise 1 mm rate 30 Hz radius 3 cm\n",
     "a `pose` sensor has no option `radius`"),
    ("sensor s: range of cup noise 1 mm rate 30 Hz radius 3 cm\n", "needs the frame its ray"),
    ("sensor s: range of cup from cam noise 1 mm rate 30 Hz\n", "needs `radius`"),
    ("sensor s: range of cup from cam in cam noise 1 mm rate 30 Hz radius 3 cm\n",
     "a `range` sensor has no option `in`"),
]


@pytest.mark.parametrize("text, words", SENSOR_BAD, ids=[w for _t, w in SENSOR_BAD])
def test_inconsistent_sensors(text, words):
    errors = _errors(HEAD + UNCERTAIN + text)
    assert any(ln == 10 and words in msg for ln, msg in errors), errors


def test_a_sensor_on_a_certain_object_and_a_twist_without_param():
    errors = _errors("task t\nobject cup at [0.6, 0.1, 0.2] m\nobject mug twist at [0, 0, 0] m\n"
                     "sensor s: pose of cup noise 1 mm rate 30 Hz\n")
    assert any(ln == 3 and "`twist` is the rate of a runtime pose" in m for ln, m in errors)
    assert any(ln == 4 and "whose pose is not uncertain" in m for ln, m in errors)
    errors = _errors("task t\nobject cup param at [0.6, 0.1, 0.2] m\n"
                     "uncertain cup: x { prior 0.6 m sigma 1 cm }\n")
    assert any(ln == 3 and "has a runtime pose" in m for ln, m in errors)


def test_sensor_settings_stay_free_as_names_elsewhere():
    """`rate`, `noise`, `radius`, `gate`, `latency` are keywords only inside `sensor`."""
    p = _check("task t\nconst rate = 2 1/s\nconst noise = 1 mm\nconst radius = 3 cm\n"
               + HEAD.replace("task t\n", "") + UNCERTAIN
               + "sensor camera: pose of cup in cam noise noise rate rate latency 0 s\n")
    assert p.sensors[0].noise == (0.001,) * 3 and p.sensors[0].rate == 2.0
