"""Vision: mask F1 and time per 1280x800 frame for brace (its shading model, and the original colour
Gaussian) beside OpenCV MOG2 and KNN, components and contours, memory bandwidth, calibration error
(host/build/brace-bench-vision, see its --help), on two sets in one run: the bundled scenes, and a
hold-out set of the hard conditions (black, white, grey and desaturated objects under strong uneven
light; brace-scenes --preset hard) generated with another seed than the one the shading model's
constants were tuned on (1401)."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from .. import paths
from ..scenes.cli import generate_backgrounds, generate_scenes
from ..scenes.conditions import HARD
from . import format_table
from .cpp_table import run_table

EXE = paths.HOST_BUILD / "brace-bench-vision"
HOLDOUT_SEED = 1402
HOLDOUT_COUNT = 24
HOLDOUT_BACKGROUNDS = 8
HOLDOUT_DIR = paths.ROOT / "out" / "bench" / f"scenes-hard-{HOLDOUT_SEED}"
HEADER: tuple[str, ...] = ()
log = logging.getLogger("bench.vision")


def holdout_set(root: Path = HOLDOUT_DIR) -> Path:
    """The hold-out scenes (s000.., background/), generated once: about 100 s on one core."""
    stamp = root / "complete"
    if not stamp.exists():
        log.info("generating the hold-out set %s", root)
        generate_scenes(root, HOLDOUT_SEED, HOLDOUT_COUNT, "s", None, cond=HARD)
        generate_backgrounds(root / "background", HOLDOUT_SEED, HOLDOUT_BACKGROUNDS, None, HARD)
        stamp.write_text(
            f"brace-scenes generate --preset hard --seed {HOLDOUT_SEED} --count {HOLDOUT_COUNT}\n"
        )
    return root


def run(repeat: int = 20, holdout: Path | None = None) -> list[tuple[str, ...]]:
    """One row per metric and set: the bundled scenes first, then the hold-out set."""
    global HEADER
    sets = [
        ("bundled", paths.DATA / "scenes"),
        (f"hard hold-out (seed {HOLDOUT_SEED})", holdout or holdout_set()),
    ]
    rows: list[tuple[str, ...]] = []
    for name, root in sets:
        header, table = run_table(EXE, ["--scenes", str(root), "--repeat", str(repeat)])
        HEADER = ("set", *header)
        rows += [(name, *r) for r in table]
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m brace_tools.bench.vision", description=__doc__)
    p.add_argument("--repeat", type=int, default=20, help="lookup repeats per scene (default 20)")
    p.add_argument(
        "--holdout", type=Path, help=f"hold-out scene folder (default: generated in {HOLDOUT_DIR})"
    )
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="bench.vision: %(message)s")
    rows = run(args.repeat, args.holdout)
    print(format_table(HEADER, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
