"""`make bench`: every benchmark, each printed as a table with its comparison run side by side in the
same run. Also written to out/bench/report.md. A benchmark whose prerequisite is missing says so
(and the run exits non-zero) instead of being silently skipped."""

from __future__ import annotations

import argparse
import importlib
import sys
import time
import traceback
from pathlib import Path

from .. import paths
from . import format_table

# (module under brace_tools.bench, keyword arguments of its run())
BENCHMARKS: list[tuple[str, dict]] = [
    ("traj_vs_ruckig", {"moves": 1000}),
    ("waypoints_vs_toppra", {"paths": 200}),
    ("plan_flow", {}),
    ("bus_schedule", {"seconds": 5.0}),
    ("planner", {"points": 1000}),
    ("tick_cost", {"moves": 5}),
    ("vision", {"repeat": 20}),
    ("e2e", {"runs": 10, "trials": 5}),
    ("reliability", {"segments": 2000}),
]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="make bench", description=__doc__)
    p.add_argument("--only", action="append", default=[], help="run only these benchmarks (repeatable)")
    p.add_argument("--out", type=Path, default=paths.ROOT / "out" / "bench" / "report.md")
    args = p.parse_args(argv)
    report: list[str] = []
    failed = 0
    for name, kwargs in BENCHMARKS:
        if args.only and name not in args.only:
            continue
        print(f"== {name}", flush=True)
        start = time.monotonic()
        try:
            module = importlib.import_module(f"{__package__}.{name}")
            rows = module.run(**kwargs)
            table = format_table(module.HEADER, rows)
        except Exception as e:  # one broken benchmark must not hide the others
            failed += 1
            table = f"benchmark {name} failed: {e}"
            traceback.print_exc()
        print(table, flush=True)
        print(f"({time.monotonic() - start:.1f} s)\n", flush=True)
        report.append(f"## {name}\n\n{table}\n")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text("# brace benchmarks\n\n" + "\n".join(report))
    tmp.replace(args.out)
    print(f"report: {args.out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
