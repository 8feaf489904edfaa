"""`make lint`: C/C++ format (clang-format), Python format and lint (ruff), function length.

Each check prints what it found; the exit status is 1 when any failed. `--junit FILE` also writes one
test case per check, which is how `make test` counts them.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from brace_tools.lint import function_length
from brace_tools.paths import ROOT

C_PATTERNS = ("*.c", "*.h", "*.cpp", "*.hpp")


@dataclass
class Outcome:
    name: str
    ok: bool
    output: str


def tracked(patterns: tuple[str, ...]) -> list[str]:
    """Files under version control (so build outputs and generated code are never checked)."""
    out = subprocess.run(["git", "ls-files", "--", *patterns], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(
            f"brace: error: git ls-files failed ({out.stderr.strip()}); run make lint inside the clone"
        )
    return out.stdout.split()


def run(cmd: list[str]) -> tuple[bool, str]:
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    return out.returncode == 0, (out.stdout + out.stderr).strip()


def clang_format() -> tuple[bool, str]:
    exe = shutil.which("clang-format")
    if exe is None:
        return False, "brace: error: clang-format not found (Debian package clang-format); run make setup"
    ok, text = run([exe, "--dry-run", "-Werror", *tracked(C_PATTERNS)])
    return ok, text if ok else text + "\nfix: make format (clang-format -i on the files named above)"


def ruff(*args: str) -> tuple[bool, str]:
    ok, text = run([sys.executable, "-m", "ruff", *args, "--no-cache"])
    return ok, text if ok else text + "\nfix: make format (ruff format; ruff check --fix)"


def lengths() -> tuple[bool, str]:
    over = function_length.too_long()
    longest = function_length.functions()[:5]
    listing = "\n".join(f"{f.length:4d}  {f.path}:{f.line}  {f.name}" for f in longest)
    if over:
        names = ", ".join(f"{f.name} ({f.length})" for f in over)
        return False, f"{listing}\nbrace: error: over {function_length.LIMIT} lines: {names}; split them"
    return True, listing


CHECKS: dict[str, Callable[[], tuple[bool, str]]] = {
    "clang-format": clang_format,
    "ruff format": lambda: ruff("format", "--check", "."),
    "ruff check": lambda: ruff("check", "."),
    "function length": lengths,
}


def write_junit(path: Path, outcomes: list[Outcome]) -> None:
    suite = ET.Element("testsuite", name="lint", tests=str(len(outcomes)))
    for o in outcomes:
        case = ET.SubElement(suite, "testcase", classname="lint", name=o.name)
        if not o.ok:
            ET.SubElement(case, "failure", message=f"{o.name} failed").text = o.output
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    ET.ElementTree(suite).write(tmp, encoding="unicode")
    tmp.replace(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m brace_tools.lint", description=__doc__.splitlines()[0])
    ap.add_argument("--junit", type=Path, help="also write the outcomes as JUnit XML to this file")
    args = ap.parse_args(argv)
    outcomes = []
    for name, check in CHECKS.items():
        ok, output = check()
        outcomes.append(Outcome(name, ok, output))
        print(f"lint: {name}: {'ok' if ok else 'FAILED'}")
        if not ok or name == "function length":
            print(output)
    if args.junit:
        write_junit(args.junit, outcomes)
    return 0 if all(o.ok for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
