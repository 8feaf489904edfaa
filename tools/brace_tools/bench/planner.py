"""Planner benchmark: host/build/brace-bench-planner (grasp search at 1,000 contour points, pruned vs
exhaustive in one run; whole plan time of the demo scene; success over the scene folders with the
failure reasons counted: the bundled scenes, 50 generated at random and 50 work cells laid out for the
arm). Rows from its --json output."""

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


# Generated scene sets the success rates are measured on (made once, reused): random layouts, as the
# bundled scenes, and work cells laid out for the 4-DOF arm whose hand cannot turn.
GENERATED = (("scenes-bench", "generate", 50, ["--no-grasps"]), ("scenes-cell", "cells", 50, []))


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


def run(points: int = 1000, scenes: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    if not BENCH.exists():
        raise RuntimeError(f"{BENCH} is missing (run make host)")
    if not scenes:
        scenes = (str(paths.DATA / "scenes"), *generated_roots())
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "bench.json"
        cmd = [str(BENCH), "--points", str(points), "--json", str(out)]
        for s in scenes:
            cmd += ["--scenes", s]
        subprocess.run(cmd, check=True, stdout=sys.stderr)
        r = json.loads(out.read_text())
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
    for root, v in r.get("success", {}).items():
        reasons = ", ".join(f"{k}: {n}" for k, n in sorted(v["reasons"].items(), key=lambda kv: -kv[1]))
        rows.append(
            (
                f"success over {Path(root).name} ({v['assemblies']} assemblies)",
                f"{v['within_tolerance']} assembled ({100 * v['within_tolerance'] / max(1, v['assemblies']):.0f}%); failures: {reasons}",
                "reasons counted",
            )
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument(
        "--scenes",
        action="append",
        default=[],
        help="scene roots (default data/scenes, out/scenes-bench and out/scenes-cell, generated if missing)",
    )
    a = ap.parse_args(argv)
    print(format_table(HEADER, run(a.points, tuple(a.scenes))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
