"""Vision: mask F1 and time per 1280x800 frame for brace, OpenCV MOG2 and KNN side by side, components
and contours, memory bandwidth, calibration error (host/build/brace-bench-vision, see its --help)."""

from __future__ import annotations

from .. import paths
from .cpp_table import run_table

EXE = paths.HOST_BUILD / "brace-bench-vision"
HEADER: tuple[str, ...] = ()


def run(repeat: int = 20) -> list[tuple[str, ...]]:
    global HEADER
    HEADER, rows = run_table(EXE, ["--repeat", str(repeat)])
    return rows
