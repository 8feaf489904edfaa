"""brace-send-plan's reading of plan.json: a waypoint motion's fields reach segment_t as brace plan
wrote them, and a bad field is refused naming it."""

from __future__ import annotations

import pytest

from brace_tools.send_plan import PlanError, plan_from_json


def doc(**seg: object) -> dict:
    first = {"position": [0.1, 0.2], "waypoint": 0, "blend_tolerance": 0.02, "start_position": [0.0, 0.1]}
    return {
        "version": 1,
        "joint_names": ["a", "b"],
        "segments": [{**first, **seg}, {"position": [0.3, 0.2], "waypoint": 1}],
    }


def test_waypoint_motion_fields_reach_the_segments() -> None:
    p = plan_from_json(doc())
    first, last = p.segments
    assert (first.waypoint, last.waypoint) == (0, 1)
    assert first.blend_tolerance == pytest.approx(0.02) and last.blend_tolerance == 0.0
    assert first.start_position[:2] == pytest.approx([0.0, 0.1]) and first.start_position[2:] == [0.0] * 6
    assert last.start_position == [0.0] * 8  # left out: a lone segment's


@pytest.mark.parametrize(
    ("field", "says"),
    [
        ({"waypoint": -1}, "segments[0].waypoint must be an integer 0..32767"),
        ({"waypoint": 1.5}, "segments[0].waypoint must be an integer 0..32767"),
        ({"blend_tolerance": float("nan")}, "segments[0].blend_tolerance must hold finite numbers"),
        ({"start_position": [0.0]}, "segments[0].start_position must be a list of 2 numbers"),
    ],
)
def test_bad_waypoint_field_is_refused_naming_it(field: dict, says: str) -> None:
    with pytest.raises(PlanError, match=says.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        plan_from_json(doc(**field))
