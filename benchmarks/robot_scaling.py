"""Memory and time of `itascc check` on large robots: URDF chains and MJCF bodies nested
one inside the other, at 100, 1,000 and 5,000 links (docs/robots.md, "Limits").

    .venv/bin/python benchmarks/robot_scaling.py          # prints a Markdown table

Each check runs in a child process under an address-space limit (RLIMIT_AS, 4 GiB by
default), so that a regression cannot take the machine down; its peak resident memory
comes from ``os.wait4``. tests/test_large_robots.py runs a short version.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def urdf_chain(n: int) -> str:
    """A URDF chain of n revolute joints (n + 1 links), alternating axes, velocity limits."""
    s = ['<robot name="chain">', '<link name="l0"/>']
    for i in range(1, n + 1):
        s.append(f'<link name="l{i}"/>')
        s.append(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/>'
                 f'<child link="l{i}"/><origin xyz="0 0 0.01"/>'
                 f'<axis xyz="0 {i % 2} {1 - i % 2}"/>'
                 '<limit lower="-1" upper="1" velocity="1" effort="1"/></joint>')
    s.append("</robot>")
    return "\n".join(s) + "\n"


def mjcf_nest(n: int) -> str:
    """MJCF: n bodies, each inside the previous one, each with a hinge."""
    opened = "".join(f'<body name="l{i}" pos="0 0 0.01"><joint name="j{i}" axis="0 {i % 2} '
                     f'{1 - i % 2}" range="-1 1"/><geom size="0.01"/>' for i in range(1, n + 1))
    custom = "".join(f'<numeric name="itasc/velocity_limit/j{i}" data="1"/>'
                     for i in range(1, n + 1))
    return (f'<mujoco><compiler angle="radian"/><custom>{custom}</custom><worldbody>'
            f'{opened}{"</body>" * n}</worldbody></mujoco>\n')


def spec(robot_file: str, n: int) -> str:
    return (f'task t\nrobot r from "{robot_file}"\nframe tip on r link l{n}\n'
            'object o at [0.1, 0, 0.1] m\nframe g on o\nchain c: cartesian g -> tip\n'
            'constraint reach: c.x -> 0 m gain 1 1/s\n')


def check(folder: Path, kind: str, n: int, limit_bytes: int) -> dict:
    """Write the robot and its spec into `folder`, run `itascc check` under the limit;
    {"kind", "links", "seconds", "max_rss_mb", "exit"}."""
    name = f"{kind}{n}"
    robot = folder / (f"{name}.urdf" if kind == "urdf" else f"{name}.xml")
    robot.write_text(urdf_chain(n) if kind == "urdf" else mjcf_nest(n))
    path = folder / f"{name}.itasc"
    path.write_text(spec(robot.name, n))

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    exe = Path(sys.executable).parent / "itascc"
    t0 = time.perf_counter()
    proc = subprocess.Popen([str(exe), "check", str(path)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, preexec_fn=limit)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    return {"kind": kind, "links": n + (1 if kind == "urdf" else 0), "joints": n,
            "seconds": seconds, "max_rss_mb": usage.ru_maxrss / 1024,
            "exit": proc.returncode, "stderr": err[-2000:]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 5000])
    ap.add_argument("--limit-gb", type=float, default=4.0)
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("urdf", "mjcf"):
            for n in args.sizes:
                rows.append(check(Path(tmp), kind, n, int(args.limit_gb * 2**30)))
    print("| file | joints | `itascc check` time (s) | peak memory (MB) | exit |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for r in rows:
        what = "URDF chain" if r["kind"] == "urdf" else "MJCF nested bodies"
        print(f"| {what} | {r['joints']} | {r['seconds']:.2f} | {r['max_rss_mb']:.0f} | "
              f"{r['exit']} |")
    return 0 if all(r["exit"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
