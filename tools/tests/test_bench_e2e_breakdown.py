"""bench.e2e's image -> plan breakdown: every stage brace run records is named with its median, the
planner's stages apart from the rest."""

from __future__ import annotations

import pytest

pytest.importorskip("lcm")
from brace_tools.bench import e2e  # noqa: E402


def run_timings(scale: float) -> dict[str, float]:
    t = {
        "load inputs": 20.0,
        "load: image": 9.0,
        "load: field of view": 3.0,
        "load: background model": 2.0,
        "background subtraction": 3.0,
        "components and contours": 6.0,
        "assembly plan": 130.0,
        "plan: scene from components": 1.5,
        "plan: planner search": 60.0,
        "plan: simulation check": 55.0,
        "plan: arm motions": 0.5,
        "publish plan": 2.0,
        "image -> plan published": 165.0,
    }
    return {k: v * scale for k, v in t.items()}


def test_breakdown_names_each_stage_with_its_median_and_the_planner_apart() -> None:
    outside, planner = e2e.breakdown([run_timings(1.0), run_timings(3.0), run_timings(2.0)])
    # medians are the scale-2 run's values
    assert outside.startswith("65.0 = load inputs 40.0 (image 18.0, field of view 6.0, background model 4.0)")
    for part in ("background subtraction 6.0", "components and contours 12.0", "scene from components 3.0"):
        assert part in outside
    assert outside.endswith("publish plan 4.0")
    assert planner == "231.0 = planner search 120.0 + simulation check 110.0 + arm motions 1.0"


def test_a_stage_missing_from_an_older_run_counts_as_zero() -> None:
    old = run_timings(1.0)
    del old["plan: scene from components"]
    outside, _ = e2e.breakdown([old])
    assert "plan: scene from components 0.0" in outside
