"""Run a C++ benchmark program that prints one Markdown table, and return it as HEADER + rows."""

from __future__ import annotations

import subprocess
from pathlib import Path


def run_table(
    exe: Path, args: list[str], timeout_s: float = 1800
) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
    if not exe.exists():
        raise RuntimeError(f"{exe} is missing; run make build")
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=timeout_s)
    if proc.returncode != 0:
        raise RuntimeError(f"{exe.name} failed (exit {proc.returncode}): {proc.stderr.strip()[-500:]}")
    rows = []
    for line in proc.stdout.splitlines():
        line = line.strip()
        if line.startswith("|") and not set(line) <= set("|-: "):
            rows.append(tuple(c.strip() for c in line.strip("|").split("|")))
    if len(rows) < 2:
        raise RuntimeError(f"{exe.name} printed no table:\n{proc.stdout[-500:]}")
    return rows[0], rows[1:]
