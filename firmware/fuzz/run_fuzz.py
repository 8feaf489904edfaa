#!/usr/bin/env python3
"""Run the firmware's libFuzzer targets one after another: first replay every committed regression
input (firmware/fuzz/regressions/<target>/), then fuzz for --seconds from the seed corpus (generated
from protocol/vectors/frames.json) plus the corpus grown by earlier runs. Prints executions and
crashes per target, writes a JSON summary (for `make bench`) and optionally JUnit XML (one testcase
per target, passed when neither a regression nor the fuzzing crashed). Exit 1 if any target crashed.

A crash leaves its input in BUILD/artifacts/<target>-crash-*: reproduce with `BUILD/fuzz_<target> FILE`,
fix the bug, and commit the input under regressions/<target>/ so every later run replays it."""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
TARGETS = ("link_rx", "link_frame", "link_message", "link_session", "ax12_parser", "controller")
log = logging.getLogger("run_fuzz")


@dataclass
class Result:
    target: str
    seconds: float
    executions: int = 0
    crashes: int = 0
    regressions: int = 0
    corpus: int = 0
    failure: str = ""
    artifacts: list[str] = field(default_factory=list)


def _stat(text: str, name: str) -> int:
    m = re.findall(rf"stat::{name}:\s*(\d+)", text)
    return int(m[-1]) if m else 0


def run_target(build: Path, target: str, seconds: float, regressions: Path = HERE / "regressions") -> Result:
    exe = build / f"fuzz_{target}"
    res = Result(target, seconds)
    regress = sorted(p for p in (regressions / target).glob("*") if p.is_file())
    if regress:
        proc = subprocess.run(
            [str(exe), "-timeout=10", *map(str, regress)], capture_output=True, text=True, errors="replace"
        )
        res.regressions = len(regress)
        if proc.returncode != 0:
            res.crashes += 1
            res.failure = f"a committed regression input crashes again:\n{proc.stderr[-4000:]}"
            return res
    corpus = build / "corpus" / target
    seeds = build / "seeds" / target
    artifacts = build / "artifacts"
    corpus.mkdir(parents=True, exist_ok=True)
    artifacts.mkdir(parents=True, exist_ok=True)
    before = set(artifacts.glob(f"{target}-*"))
    argv = [
        str(exe),
        f"-max_total_time={seconds:g}",
        "-print_final_stats=1",
        "-timeout=10",
        "-rss_limit_mb=2048",
        f"-artifact_prefix={artifacts}/{target}-",
        str(corpus),
        str(seeds),
    ]
    dictionary = build / "dicts" / f"{target}.dict"
    if dictionary.is_file():
        argv.insert(1, f"-dict={dictionary}")
    log.info("%s", " ".join(argv))
    proc = subprocess.run(argv, capture_output=True, text=True, errors="replace")
    res.executions = _stat(proc.stderr, "number_of_executed_units")
    res.corpus = sum(1 for _ in corpus.iterdir())
    res.artifacts = sorted(str(p) for p in set(artifacts.glob(f"{target}-*")) - before)
    if proc.returncode != 0:
        res.crashes += 1
        tail = "\n".join(proc.stderr.splitlines()[-60:])
        res.failure = f"libFuzzer exit {proc.returncode}; input: {', '.join(res.artifacts) or '?'}\n{tail}"
    return res


def write_junit(results: list[Result], path: Path, name: str = "fuzz smoke (libFuzzer)") -> None:
    suite = ET.Element(
        "testsuite", name=name, tests=str(len(results)), failures=str(sum(1 for r in results if r.crashes))
    )
    for r in results:
        case = ET.SubElement(
            suite, "testcase", classname="fuzz", name=f"fuzz_{r.target}_no_crash", time=f"{r.seconds:g}"
        )
        summary = f"executions {r.executions}, regressions replayed {r.regressions}, corpus {r.corpus}"
        ET.SubElement(case, "system-out").text = summary
        if r.crashes:
            ET.SubElement(case, "failure", message="crash").text = r.failure
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    ET.ElementTree(suite).write(tmp, encoding="unicode", xml_declaration=True)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build", type=Path, required=True, help="directory with fuzz_<target> and seeds/")
    p.add_argument("--seconds", type=float, default=60.0, help="fuzzing time per target (default 60)")
    p.add_argument(
        "--targets",
        default=",".join(TARGETS),
        help="comma-separated subset, or other targets whose fuzz_<target> is in --build",
    )
    p.add_argument(
        "--regressions",
        type=Path,
        default=HERE / "regressions",
        help="committed crash inputs, <dir>/<target>/* (default: the firmware's)",
    )
    p.add_argument("--junit", type=Path, help="write JUnit XML here")
    p.add_argument("--suite", default="fuzz smoke (libFuzzer)", help="JUnit testsuite name")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    targets = [t for t in args.targets.split(",") if t]
    unknown = {t for t in targets if t not in TARGETS and not (args.build / f"fuzz_{t}").is_file()}
    if unknown or args.seconds <= 0:
        print(
            f"brace: error: bad arguments ({', '.join(sorted(unknown)) or 'seconds <= 0'}); "
            f"targets are {', '.join(TARGETS)}",
            file=sys.stderr,
        )
        return 2
    results = []
    for t in targets:
        start = time.monotonic()
        r = run_target(args.build, t, args.seconds, args.regressions)
        r.seconds = round(time.monotonic() - start, 1)
        results.append(r)
        print(
            f"fuzz_{t:14s} executions {r.executions:9d}  crashes {r.crashes}  regressions replayed "
            f"{r.regressions}  corpus {r.corpus}  ({r.seconds:.1f} s)",
            flush=True,
        )
        if r.failure:
            print(r.failure, file=sys.stderr)
    summary = {
        "utime": time.time_ns() // 1000,
        "seconds_per_target": args.seconds,
        "targets": [asdict(r) for r in results],
    }
    tmp = args.build / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=1))
    os.replace(tmp, args.build / "summary.json")
    if args.junit:
        write_junit(results, args.junit, args.suite)
    return 1 if any(r.crashes for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
