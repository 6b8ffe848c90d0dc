"""The demo scenarios, end to end: ``python -m scenarios.demo [--scenario S] --out DIR``.

- ``pinch`` (default, ``make demo``): the paper's reference scenario, two MuJoCo runs of
  ``specs/pinch_grasp.itasc`` with and without the manipulability index, the same
  controllers in the kinematic simulation, figures and ``summary.md`` with the paper's
  four claims (``scenarios/paper.py``, docs/scenario.md);
- ``paper-geometry``: the same with ``examples/specs/paper_geometry.itasc``, a placement
  of the glass (a raised table) where the index drives h to the lower limit, as the
  paper's Fig. 6b shows (docs/scenario.md, "Claim 2, mapped");
- ``envelope``: the envelope grasp of a ball (``scenarios/envelope.py``,
  docs/envelope.md).

The claim-2 map (``python -m scenarios.claim2_map``) and the contact-point grasp
(``python -m scenarios.contacts``) are separate commands.
"""

from __future__ import annotations

import argparse
import sys

from scenarios.common import default_spec

SCENARIOS = ("pinch", "paper-geometry", "envelope")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m scenarios.demo",
                                 description="Run the paper's pinch-grasp scenario twice "
                                             "(with / without the manipulability index) in "
                                             "MuJoCo and kinematically, and write traces, "
                                             "figures and a summary; or another scenario.")
    ap.add_argument("--out", default="out", help="output folder (default: out)")
    ap.add_argument("--spec", default=None,
                    help="spec (default: the scenario's, e.g. specs/pinch_grasp.itasc)")
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated seconds per run (default: until the last phase ran 6 s)")
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate, Hz")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--skip-runs", action="store_true",
                    help="do not simulate: redo figures and summary from existing traces")
    ap.add_argument("--scenario", choices=SCENARIOS, default="pinch",
                    help="pinch: the paper's two runs (default); paper-geometry: the same "
                         "with the raised table of examples/specs/paper_geometry.itasc; "
                         "envelope: the envelope grasp of specs/envelope_grasp.itasc "
                         "(docs/envelope.md)")
    return ap


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    if args.rate <= 0:
        print(f"python -m scenarios.demo: error: --rate must be > 0, got {args.rate:g}",
              file=sys.stderr)
        return 2
    if args.scenario == "envelope":
        from scenarios import envelope

        return envelope.main(args)
    from scenarios import paper

    if args.scenario == "paper-geometry":
        return paper.main(args, spec=default_spec("paper_geometry.itasc", "examples/specs"),
                          title="Pinch grasp on a raised table (paper geometry): summary",
                          scenario_flag="paper-geometry")
    return paper.main(args)


if __name__ == "__main__":
    sys.exit(main())
