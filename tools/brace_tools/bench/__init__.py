"""brace benchmarks: each module compares one part of brace with its peer and returns table rows.

A benchmark module exposes ``HEADER`` (column names), ``run(...) -> list[tuple[str, ...]]`` (one row
per metric, default arguments give the documented benchmark) and ``main(argv) -> int`` (its CLI).
``format_table`` prints such rows as a Markdown table.
"""

from __future__ import annotations

from collections.abc import Sequence


def format_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Markdown table with columns padded to their widest cell."""
    cells = [list(map(str, header))] + [list(map(str, r)) for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]

    def line(r: Sequence[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |"

    out = [line(cells[0]), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(r) for r in cells[1:]]
    return "\n".join(out)
