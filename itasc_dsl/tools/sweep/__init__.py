"""``itascc sweep``: many runs of a spec over object poses, parameters, ``--set`` values
and scene options, on a local process pool or a Ray cluster (docs/sweep.md).

    from itasc_dsl.tools.sweep import load_description, sweep
    report = sweep("specs/pinch_grasp.itasc", load_description("poses.yaml"), "out/sweep")
    report.summary["success_rate"], report.results   # results.csv: one row per run

The modules, in the order a sweep uses them: ``description`` (the YAML file and the
command-line ranges, the draws), ``plan`` (check, compile once per group, validate,
pack), ``runner`` (one run, in a worker), ``local`` and ``ray_backend`` (where runs
execute), ``store`` (the results file, resuming), ``summary`` (success rate, worst cases,
figures), ``sweep`` (the whole), ``expr`` (metrics and success conditions).
"""

from .description import Description, load_description, merge, parse_cli_law
from .plan import plan_sweep
from .summary import wilson
from .sweep import SweepReport, run_sweep, sweep

__all__ = ["Description", "load_description", "merge", "parse_cli_law", "plan_sweep",
           "run_sweep", "sweep", "SweepReport", "wilson"]
