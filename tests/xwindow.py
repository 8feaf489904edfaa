"""A brace window on a real X server (Xvfb), driven by xdotool as a user's mouse and keys, and its
content read back (python-xlib): what the window tests share. The `display` fixture is conftest's."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator

import numpy as np
import pytest

needs_x = pytest.mark.skipif(
    not (shutil.which("Xvfb") and shutil.which("xdotool")),
    reason="Xvfb and xdotool (make setup installs them)",
)


def xvfb() -> Iterator[str]:
    """A private X server; its display name ("-displayfd" picks a free number)."""
    r, w = os.pipe()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(w), "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
        pass_fds=(w,),
        stderr=subprocess.DEVNULL,
    )
    os.close(w)
    try:
        with os.fdopen(r) as f:
            number = f.readline().strip()
        assert number, "Xvfb did not start"
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(10)


def xdotool(disp: str, *args: object) -> str:
    r = subprocess.run(
        ["xdotool", *map(str, args)],
        env={**os.environ, "DISPLAY": disp},
        capture_output=True,
        text=True,
        timeout=10,
    )
    return r.stdout


def click_at(disp: str, win: int, ox: int, oy: int, points, pause_s: float = 0.3) -> None:  # noqa: ANN001
    """Left clicks, as a user's mouse, at image points (u, v) of an image shown at (ox, oy) in the window."""
    for u, v in points:
        xdotool(disp, "mousemove", "--window", win, round(ox + u), round(oy + v), "click", "1")
        time.sleep(pause_s)


def window(disp: str, name: str, timeout_s: float = 30.0) -> int:
    """The X id of the window titled `name`, once it is there."""
    pattern = "^" + "".join(f"[{c}]" if c in ".[]()*+?{}|^$" else c for c in name) + "$"  # xdotool: a regex
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        found = xdotool(disp, "search", "--name", pattern).split()
        if found:
            return int(found[0])
        time.sleep(0.2)
    raise AssertionError(f"the {name} window did not appear")


def screenshot(disp: str, win: int) -> np.ndarray:
    """The window's content, BGR."""
    from Xlib import X
    from Xlib import display as xdisplay

    d = xdisplay.Display(disp)
    try:
        w = d.create_resource_object("window", win)
        g = w.get_geometry()
        raw = w.get_image(0, 0, g.width, g.height, X.ZPixmap, 0xFFFFFFFF)
        return np.frombuffer(raw.data, dtype=np.uint8).reshape(g.height, g.width, 4)[:, :, :3].copy()
    finally:
        d.close()


def image_origin(shot: np.ndarray) -> tuple[int, int]:
    """Where the image sits in the window: the top left of the black instruction bar brace's windows
    draw over the image (the toolkit's own toolbar and frame are never pure black over a whole row)."""
    black = np.all(shot == 0, axis=2)
    rows = np.flatnonzero(black.sum(axis=1) > 1000)
    assert rows.size, "no instruction bar in the window: the overlay is not shown"
    y = int(rows[0])
    return int(np.flatnonzero(black[y])[0]), y


def first_frame(disp: str, win: int, timeout_s: float = 20.0) -> tuple[np.ndarray, int, int]:
    """The window's content once brace has drawn into it (its bar is there and two screenshots 0.2 s
    apart agree: a window caught mid-paint showed the bar over a still black image), and where the
    image sits."""
    end = time.monotonic() + timeout_s
    last = None
    while True:
        shot = screenshot(disp, win)
        drawn = np.all(shot == 0, axis=2).sum(axis=1).max() > 1000
        if (drawn and last is not None and np.array_equal(shot, last)) or time.monotonic() > end:
            return (shot, *image_origin(shot))
        last = shot if drawn else None
        time.sleep(0.2)


def shows_image(shot: np.ndarray, ox: int, oy: int, image: np.ndarray) -> float:
    """How well the window below its bar shows `image` (BGR): the best normalised correlation."""
    import cv2

    h, w = image.shape[:2]
    seen = cv2.cvtColor(shot[oy + 60 : oy + h, ox : ox + w], cv2.COLOR_BGR2GRAY)
    frame = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)[60:h, : seen.shape[1]]
    return float(cv2.matchTemplate(seen, frame[: seen.shape[0]], cv2.TM_CCOEFF_NORMED).max())


def locate(shot: np.ndarray, image: np.ndarray, size: int = 160) -> tuple[int, int, float]:
    """Where `image` (BGR) sits in the window's content: the window origin of its top left pixel and
    how well a patch from its middle matches there (normalised correlation, 1 = the same pixels)."""
    import cv2

    h, w = image.shape[:2]
    y0, x0 = h // 2 - size // 2, w // 2 - size // 2
    patch = cv2.cvtColor(image[y0 : y0 + size, x0 : x0 + size], cv2.COLOR_BGR2GRAY)
    seen = cv2.cvtColor(shot, cv2.COLOR_BGR2GRAY)
    scores = cv2.matchTemplate(seen, patch, cv2.TM_CCOEFF_NORMED)
    _, best, _, (x, y) = cv2.minMaxLoc(scores)
    return x - x0, y - y0, float(best)


def wait_drawn(
    disp: str, win: int, image: np.ndarray, timeout_s: float = 20.0, enough: float = 0.8
) -> tuple[np.ndarray, int, int, float]:
    """The window's content once it shows `image` (a correlation above `enough`, or at the timeout),
    with where and how well."""
    end = time.monotonic() + timeout_s
    while True:
        shot = screenshot(disp, win)
        ox, oy, corr = locate(shot, image) if min(shot.shape[:2]) > 200 else (0, 0, 0.0)
        if corr > enough or time.monotonic() > end:
            return shot, ox, oy, corr
        time.sleep(0.2)


def locate_scaled(shot: np.ndarray, image: np.ndarray) -> tuple[int, int, float, float]:
    """As locate, for a window that shows the image scaled to its size (WINDOW_NORMAL): the origin,
    the scale and the correlation of the best of a range of scales."""
    import cv2

    seen = cv2.cvtColor(shot, cv2.COLOR_BGR2GRAY)
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    best = (0, 0, 0.0, -1.0)
    for scale in np.linspace(0.1, 1.0, 46):
        w, h = int(image.shape[1] * scale), int(image.shape[0] * scale)
        if w > seen.shape[1] or h > seen.shape[0] or w < 40:
            continue
        scores = cv2.matchTemplate(
            seen, cv2.resize(gray, (w, h), interpolation=cv2.INTER_AREA), cv2.TM_CCOEFF_NORMED
        )
        _, corr, _, (x, y) = cv2.minMaxLoc(scores)
        if corr > best[3]:
            best = (x, y, float(scale), float(corr))
    return best
