"""The collision study on `itascc sweep` (examples/sweeps/collision_mc.yaml, docs/collision.md
"The Monte Carlo study"), cut to its first placement and 3 s: the sweep's rows against
the study's own harness (scenarios/collision.py: run_one on the same controllers and the
same placement, measured by MuJoCo's contacts and mj_geomDistance in a replay).

Oracle: MuJoCo's collision detection and mj_geomDistance (through run_one's replay), and
the placements of scenarios.collision.placements (the study's draws).
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "specs" / "avoid_glass.itasc"
SWEEP = ROOT / "examples" / "sweeps" / "collision_mc.yaml"
DURATION = 3.0  # s: long enough for the hand to reach the glass without avoidance


@pytest.mark.slow
def test_the_study_on_itascc_sweep(tmp_path):
    from itasc_dsl.cli import main
    from scenarios import collision as sc

    out, build = tmp_path / "sweep", tmp_path / "build"
    rc = main(["sweep", str(SPEC), "-d", str(SWEEP), "--runs", "1", "--duration",
               str(DURATION), "--jobs", "2", "--out", str(out), "--build-dir", str(build),
               "--no-progress", "--no-figures"])
    assert rc == 0
    with (out / "results.csv").open() as fh:
        rows = {r["set.avoidance"]: r for r in csv.DictReader(fh)}
    assert set(rows) == {"on", "off"}
    x, y = sc.placements(1)[0]  # the study's first placement, the sweep's too
    for r in rows.values():
        assert (float(r["pose.obstacle.x"]), float(r["pose.obstacle.y"])) == (x, y)
        assert r["outcome"] in ("success", "failure"), r["reason"]
    # the sweep's controllers, by their avoidance flag
    dirs = {}
    for manifest in build.glob("*/*.yaml"):
        flags = yaml.safe_load(manifest.read_text(encoding="utf-8"))["extra"]["flags"]
        dirs["on" if flags["avoidance"] else "off"] = manifest.parent
    assert set(dirs) == {"on", "off"}, list(build.iterdir())
    for mode, r in rows.items():
        ref = sc.run_one(dirs[mode], x, y, tmp_path / mode, duration=DURATION)
        gap = float(r["min_gap_m"])
        # the same controller in the same scene: the same closed loop in both harnesses, but
        # for the placement, which run_one's scene writes to 1e-6 m (scene_text) and the
        # sweep to full precision (measured: 5e-9 m apart)
        assert gap == pytest.approx(ref["min_controller_gap_m"], abs=1e-6)
        # the controller's clearance is a lower bound of MuJoCo's distance (same run)
        assert ref["min_controller_gap_m"] <= ref["min_clearance_m"] + 1e-12
        if mode == "on":
            assert ref["contact_steps"] == 0
            assert gap >= sc.MARGIN - sc.CLEARANCE_SLACK
        else:  # without avoidance the hand hits the glass, and the sweep's gap shows it
            assert ref["contact_steps"] > 0
            assert gap < 0
