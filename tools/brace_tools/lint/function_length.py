"""The longest functions of firmware/core and host/src, and a failure for any over the limit.

Length is counted the way a reader sees it: from the line that names the function to its closing
brace, comments and blank lines included (lizard's `length`). `python -m brace_tools.lint.function_length
--top 20` lists the longest whatever their length.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import lizard

from brace_tools.paths import ROOT

LIMIT = 60  # lines; STYLE.md: "no function over ~60 lines"
CHECKED = ("firmware/core", "host/src")
SUFFIXES = (".c", ".h", ".cpp", ".hpp")


@dataclass(frozen=True)
class Function:
    path: str
    line: int
    name: str
    length: int


def functions(folders: tuple[str, ...] = CHECKED, root: Path = ROOT) -> list[Function]:
    """Every function defined in the C and C++ files under `folders`, longest first."""
    found = []
    for folder in folders:
        for path in sorted((root / folder).rglob("*")):
            if path.suffix not in SUFFIXES or not path.is_file():
                continue
            info = lizard.analyze_file(str(path))
            rel = str(path.relative_to(root))
            found += [
                Function(rel, f.start_line, f.long_name.split("(")[0], f.length) for f in info.function_list
            ]
    return sorted(found, key=lambda f: (-f.length, f.path, f.line))


def too_long(limit: int = LIMIT, root: Path = ROOT) -> list[Function]:
    """Functions over `limit` lines, longest first."""
    return [f for f in functions(root=root) if f.length > limit]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--limit", type=int, default=LIMIT, help=f"longest allowed function, lines (default {LIMIT})"
    )
    ap.add_argument("--top", type=int, default=10, help="how many of the longest to list (default 10)")
    args = ap.parse_args(argv)
    if args.limit < 1 or args.top < 0:
        ap.error("--limit must be >= 1 and --top >= 0")
    found = functions()
    for f in found[: args.top]:
        print(f"{f.length:4d}  {f.path}:{f.line}  {f.name}")
    over = [f for f in found if f.length > args.limit]
    if over:
        print(
            f"brace: error: {len(over)} function(s) over {args.limit} lines ({', '.join(f.name for f in over)}); "
            "split each into functions of one idea",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
