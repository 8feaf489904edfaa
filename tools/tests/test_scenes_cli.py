"""brace-scenes command line: help, usage errors, runtime errors, check of a scene folder."""

from __future__ import annotations

import subprocess
import sys

from brace_tools.paths import DATA


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "brace_tools.scenes.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_help_exits_zero_and_lists_subcommands():
    r = _run("--help")
    assert r.returncode == 0
    for sub in ("bundle", "generate", "cells", "background", "demo", "grasps", "sheet", "check"):
        assert sub in r.stdout


def test_usage_error_exits_two():
    assert _run("generate", "--out", "x").returncode == 2  # --count missing
    assert _run("generate", "--count", "-1", "--out", "x").returncode == 2
    assert _run("nonsense").returncode == 2


def test_missing_scene_folder_is_a_runtime_error_with_the_brace_error_line(tmp_path):
    r = _run("grasps", "--scenes", str(tmp_path), "--out", str(tmp_path / "g.svm"))
    assert r.returncode == 1
    assert r.stderr.startswith("brace: error: ")
    assert not (tmp_path / "g.svm").exists()


def test_check_accepts_the_bundled_scenes():
    r = _run("check", "--scenes", str(DATA / "scenes"))
    assert r.returncode == 0, r.stderr
    assert "scenes OK" in r.stdout


def test_check_rejects_a_mask_that_disagrees_with_labels(tmp_path):
    import shutil

    import cv2

    shutil.copytree(DATA / "scenes" / "s000", tmp_path / "s000")
    mask = cv2.imread(str(tmp_path / "s000" / "mask.png"), cv2.IMREAD_GRAYSCALE)
    mask[:10, :10] = 255
    cv2.imwrite(str(tmp_path / "s000" / "mask.png"), mask)
    r = _run("check", "--scenes", str(tmp_path))
    assert r.returncode == 1 and "disagree" in r.stderr
