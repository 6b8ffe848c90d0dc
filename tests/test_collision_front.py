"""`avoid` and `clearance` in the front end: fmt round trip, which pairs are kept and
which are left out (same rigid body, adjacent links, shapes no joint moves), names of
shapes and groups. The kinematic tree the expectations come from is read off
specs/models/lwr_sdh.xml by hand (see each test)."""

from __future__ import annotations

from cli_helpers import ROOT

from itasc_dsl.front.check import check
from itasc_dsl.front.fmt import format_spec
from itasc_dsl.front.irdump import to_plain
from itasc_dsl.front.parser import parse, source_from_bytes

HEAD = """task t
flag avoidance = on
robot lwr from "../../specs/models/lwr_sdh.xml" {
    group arm = arm_j1, arm_j2, arm_j3, arm_j4, arm_j5, arm_j6, arm_j7
    group hand = f1_base, f1_distal, f2_base, f2_distal, f3_base, f3_distal, f1_rot, f2_rot
}
scene "models/glass_obstacle_scene.xml"
object obstacle param at [0.45, 0.0, 0.15] m
constraint a: q.arm -> 0 deg
"""


def _check(text: str):
    name = "examples/specs/t.itasc"
    source = source_from_bytes(text.encode(), name, ROOT / name)
    return check(parse(source), source)[0], source


def _plain(program):
    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if k != "at"}
        if isinstance(x, list):
            return [strip(v) for v in x]
        return x
    return strip(to_plain(program))


def test_fmt_round_trip_keeps_every_option():
    text = HEAD + (
        "clearance gap:   hand,arm with obstacle\n"
        "avoid arm , hand with obstacle, table margin 2 cm activation 6 cm gain 3 1/s "
        "if avoidance except in lift\n"
        "avoid self margin 5 mm\n"
        "avoid hand with table margin 2 cm allowance 0.5 mm\n"
        "phase reach {\n    activate a\n    next lift when elapsed > 1 s\n}\n"
        "phase lift {\n    activate a\n}\n")
    program, source = _check(text)
    once = format_spec(parse(source), source)
    assert "clearance gap: hand, arm with obstacle\n" in once
    assert ("avoid arm, hand with obstacle, table margin 2 cm activation 6 cm gain 3 1/s "
            "if avoidance except in lift\n") in once
    assert "avoid self margin 5 mm\n" in once
    assert "avoid hand with table margin 2 cm allowance 0.5 mm\n" in once
    again, again_source = _check(once)
    assert format_spec(parse(again_source), again_source) == once
    assert _plain(again) == _plain(program)
    first = program.avoidances[0]
    assert (first.margin, first.activation, first.gain, first.excepted) == (
        0.02, 0.06, 3.0, ("lift",))
    assert program.avoidances[1].margin == 0.005
    assert program.avoidances[1].activation == 0.05  # the default, > 2 margins
    assert program.avoidances[1].allowance == 0.0 and program.avoidances[1].held == 0.005
    third = program.avoidances[2]
    # the rows hold the margin plus the allowance; the default activation 5 cm (> twice it)
    assert (third.margin, third.allowance) == (0.02, 0.0005)
    assert abs(third.held - 0.0205) < 1e-15 and third.activation == 0.05


def test_self_pairs_left_out_by_the_tree():
    # lwr_sdh.xml: a chain base - link1 - ... - link7 (each a joint), the palm fixed to
    # link7, knuckles without shapes between the palm and f1/f2 (two joints each), f3's
    # proximal on the palm through one joint, each distal on its proximal.
    program, _ = _check(HEAD + "avoid self\n")
    av = program.avoidances[0]
    reason = {frozenset((a, b)): r for a, b, r in av.excluded}
    kept = {frozenset(p) for p in av.pairs}

    def why(a, b):
        return reason.get(frozenset((a, b)))

    assert why("arm_link7_geom", "sdh_palm_geom") == "same rigid body"
    for a, b in [("lwr_base_geom", "arm_link1_geom"), ("arm_link3_geom", "arm_link4_geom"),
                 ("arm_link6_geom", "arm_link7_geom"),
                 # link6 to the palm: joint 7 only (link7 and the palm are one body)
                 ("arm_link6_geom", "sdh_palm_geom"),
                 # the palm to f1's proximal: the knuckle carries no shape
                 ("sdh_palm_geom", "f1_proximal_geom"), ("sdh_palm_geom", "f3_proximal_geom"),
                 ("f2_proximal_geom", "f2_distal_geom")]:
        assert why(a, b) == "adjacent links", (a, b)
    for a, b in [("arm_link1_geom", "arm_link3_geom"), ("arm_link4_geom", "sdh_palm_geom"),
                 ("f1_distal_geom", "f3_distal_geom"), ("f1_proximal_geom", "f2_proximal_geom"),
                 ("sdh_palm_geom", "f1_distal_geom")]:
        assert frozenset((a, b)) in kept, (a, b)
    assert not kept & set(map(frozenset, reason)), "a pair both kept and left out"
    n = len(program.shapes)
    assert len(av.pairs) + len(av.excluded) == n * (n - 1) // 2


def test_world_pairs_and_names():
    program, _ = _check(HEAD + "avoid lwr with world\navoid hand with obstacle\n")
    world, hand = program.avoidances
    reason = {frozenset((a, b)): r for a, b, r in world.excluded}
    # the base does not move, and neither do the table, the floor and the glass's pose
    # with the joints: nothing a joint velocity could change
    for other in ("table_top", "floor", "obstacle_geom"):
        assert reason[frozenset(("lwr_base_geom", other))] == "neither moves with the joints"
    assert ("arm_link1_geom", "table_top") in world.pairs
    # a joint group's shapes are those of the links its joints move: the fingers, not
    # the palm (arm_j7 moves it)
    assert {a for a, _ in hand.pairs} == {
        "f1_proximal_geom", "f1_distal_geom", "f2_proximal_geom", "f2_distal_geom",
        "f3_proximal_geom", "f3_distal_geom"}
    assert {b for _, b in hand.pairs} == {"obstacle_geom"}
    obstacle = next(s for s in program.shapes if s.name == "obstacle_geom")
    assert (obstacle.kind, obstacle.owner, obstacle.owner_name) == ("cylinder", "object",
                                                                     "obstacle")
    assert obstacle.size == (0.04, 0.15)
