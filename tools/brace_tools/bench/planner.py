"""Planner benchmark: host/build/brace-bench-planner (grasp search at 1,000 contour points, pruned vs
exhaustive in one run; whole plan time of the demo scene; success over the scene folders with the
failure reasons counted: the bundled scenes, 100 generated at random within the fixed arm's reach
on the tuning seed and 100 on a hold-out seed, and 50 work cells laid out for the 4-DOF arm). The default arm (data/arm/reactor.yaml, wrist rotate) stands at the work cell's fixed base
(data/calib/cell.yaml); the Pincher's success rates beside it, its base placed per scene by the layout
helper (--place-arm), as it needs. Rows from its --json output."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from .. import paths
from . import format_table

HEADER = ("planner", "result", "target")
BENCH = paths.ROOT / "host" / "build" / "brace-bench-planner"


# Generated scene sets the success rates are measured on (made once, reused): random layouts within
# the fixed arm's reach (the default cell) of the seed the planner was tuned on (brace-scenes'
# default, 1000) and of a hold-out seed (1401), and work cells laid out for the 4-DOF arm whose hand
# cannot turn.
CELL = paths.DATA / "calib" / "cell.yaml"
FIXED = ["--no-grasps", "--prefix", "f", "--cell", str(CELL)]
GENERATED = (
    ("scenes-fixed", "generate", 100, FIXED),
    ("scenes-fixed-1401", "generate", 100, [*FIXED, "--seed", "1401"]),
    ("scenes-cell", "cells", 50, []),
)


def generated_roots() -> list[str]:
    roots = []
    for folder, command, count, extra in GENERATED:
        out = paths.ROOT / "out" / folder
        if len(list(out.glob("*/scene.json"))) < count:
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "brace_tools.scenes.cli",
                    command,
                    "--count",
                    str(count),
                    "--out",
                    str(out),
                    *extra,
                ],
                check=True,
                stdout=sys.stderr,
            )
        roots.append(str(out))
    return roots


PINCHER = paths.DATA / "arm" / "pincher.yaml"


def bench_json(cmd: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "bench.json"
        subprocess.run([*cmd, "--json", str(out)], check=True, stdout=sys.stderr)
        return json.loads(out.read_text())


def success_rows(r: dict, who: str) -> list[tuple[str, ...]]:
    rows = []
    for root, v in r.get("success", {}).items():
        reasons = ", ".join(f"{k}: {n}" for k, n in sorted(v["reasons"].items(), key=lambda kv: -kv[1]))
        rate = 100 * v["within_tolerance"] / max(1, v["assemblies"])
        rows.append(
            (
                f"{who}: success over {Path(root).name} ({v['assemblies']} assemblies, {v.get('base', '')})",
                f"{v['within_tolerance']} assembled ({rate:.0f}%), mean {v.get('mean_ms', 0):.1f} ms; "
                f"failures: {reasons or 'none'}",
                ">= 95%" if who == "reactor" else "beside it",
            )
        )
    return rows


def run(points: int = 1000, scenes: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    if not BENCH.exists():
        raise RuntimeError(f"{BENCH} is missing (run make host)")
    if not scenes:
        scenes = (str(paths.DATA / "scenes"), *generated_roots())
    roots = [arg for s in scenes for arg in ("--scenes", s)]
    r = bench_json([str(BENCH), "--points", str(points), *roots])
    pincher = bench_json(
        [str(BENCH), "--arm", str(PINCHER), "--place-arm", "--skip-exhaustive", "--repeats", "3", *roots]
    )
    s, p = r["search"], r["plan"]
    ratio = s["exhaustive"]["scored"] / max(1, s["pruned"]["scored"])
    rows = [
        (
            f"grasp search, {s['points']} pts/object: candidates scored exhaustive / pruned",
            f"{s['exhaustive']['scored']} / {s['pruned']['scored']} ({ratio:.0f}x), "
            f"{s['exhaustive']['seconds'] * 1e3:.0f} / {s['pruned']['seconds'] * 1e3:.0f} ms, same best: {s['same_best']}",
            ">= 100x, same best",
        ),
        (
            f"whole plan, {p['scene']}",
            f"median {p['median_ms']:.1f} ms, max {p['max_ms']:.1f} ms",
            "<= 20 ms",
        ),
    ]
    return rows + success_rows(r, "reactor") + success_rows(pincher, "pincher")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument(
        "--scenes",
        action="append",
        default=[],
        help="scene roots (default data/scenes, out/scenes-fixed, out/scenes-fixed-1401 and out/scenes-cell, "
        "generated if missing)",
    )
    a = ap.parse_args(argv)
    print(format_table(HEADER, run(a.points, tuple(a.scenes))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
