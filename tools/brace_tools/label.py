"""brace-label: label 3-contact grasps on a scene image and append them to a libsvm dataset.

Click three points near the objects' outlines (p1, p2: the fingers on one object; p3: the third
contact on the other), then press g (good) or b (bad); u undoes the last grasp, r resets the clicks,
q quits. Each grasp becomes a line `+1|-1 1:f1 ... 9:f9` of OUT (the features of data/README.md,
computed from the image contours at the nearest contour points), and a record in OUT's companion
`.json` (clicks, contacts, object ids): the labelling resumes from it on the next start.

Without a display (or with --clicks / --lcm) it runs non-interactively:
  --clicks "u,v u,v u,v g; u,v u,v u,v b; u"   three clicks and a key per grasp, `u` alone undoes
  --lcm N                                      N grasps from click_t messages on BRACE_CLICKS
                                               (three clicks, then a click whose key is g/b, or key u)
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .scenes.dataset import format_line
from .scenes.features import extract_contours, features
from .scenes.scene_io import load_scene, read_png, read_scene_image, write_json_atomic, write_text_atomic

log = logging.getLogger("brace-label")
MAX_CLICK_DISTANCE_PX = 25.0


class LabelError(RuntimeError):
    """A click or a file the labelling cannot use."""


@dataclass
class Session:
    """The labelled grasps of one output file, resumed from its companion .json."""

    out: Path
    scene: str
    records: list[dict] = field(default_factory=list)

    @property
    def meta_path(self) -> Path:
        return self.out.with_suffix(".json")

    @classmethod
    def resume(cls, out: Path, scene: str) -> Session:
        s = cls(out=out, scene=scene)
        if s.meta_path.exists():
            doc = json.loads(s.meta_path.read_text(encoding="utf-8"))
            if doc.get("version") != 1:
                raise LabelError(f"{s.meta_path}: unknown version")
            s.records = list(doc.get("records", []))
            log.info("resuming %s: %d grasps labelled", out, len(s.records))
        return s

    def save(self) -> None:
        write_text_atomic(self.out, "".join(r["line"] + "\n" for r in self.records))
        write_json_atomic(self.meta_path, {"version": 1, "tool": "brace-label", "records": self.records})

    def add(self, record: dict) -> None:
        self.records.append(record)
        self.save()

    def undo(self) -> bool:
        if not self.records:
            return False
        self.records.pop()
        self.save()
        return True


class Labeller:
    """Turns three clicks (image px) and a key into a dataset record."""

    def __init__(self, folder: Path) -> None:
        self.scene = load_scene(folder)
        self.image = read_scene_image(folder)
        fov = read_png(folder / "fov.png", colour=False)
        labels = read_png(folder / "labels.png", colour=False)
        self.contours = extract_contours(self.image, fov, labels, self.scene.camera)

    def nearest(self, uv: tuple[float, float]) -> tuple[int, int, float]:
        """(object id, contour index, distance px) of the contour point nearest the click."""
        best = (-1, -1, np.inf)
        for oid, c in self.contours.items():
            d = np.linalg.norm(c.points_px - np.asarray(uv, dtype=float), axis=1)
            i = int(d.argmin())
            if d[i] < best[2]:
                best = (oid, i, float(d[i]))
        return best

    def record(self, clicks: list[tuple[float, float]], key: str) -> dict:
        if len(clicks) != 3:
            raise LabelError(f"a grasp needs 3 clicks, got {len(clicks)}")
        if key not in ("g", "b"):
            raise LabelError(f"key {key!r} is not g or b")
        hits = [self.nearest(c) for c in clicks]
        for k, (_, _, d) in enumerate(hits):
            if d > MAX_CLICK_DISTANCE_PX:
                raise LabelError(
                    f"click {k + 1} at {clicks[k]} is {d:.0f} px from any outline (max {MAX_CLICK_DISTANCE_PX:.0f})"
                )
        (a1, i1, _), (a2, i2, _), (b, i3, _) = hits
        if a1 != a2:
            raise LabelError("the two finger clicks are on different objects")
        if b == a1:
            raise LabelError("the third click must be on the other object")
        ca, cb = self.contours[a1], self.contours[b]
        p = np.stack([ca.points_mm[i1], ca.points_mm[i2], cb.points_mm[i3]])
        n = np.stack([ca.normals_mm[i1], ca.normals_mm[i2], cb.normals_mm[i3]])
        f = features(p, n, ca.centroid_mm)
        label = 1 if key == "g" else -1
        return {
            "scene": self.scene.id,
            "clicks_px": [list(map(float, c)) for c in clicks],
            "fingers_id": a1,
            "third_id": b,
            "contacts_mm": [[round(float(v), 4) for v in q] for q in p],
            "label": label,
            "line": format_line(label, f),
        }


def parse_clicks(text: str) -> list[tuple[list[tuple[float, float]], str]]:
    """`u,v u,v u,v g; ...; u` -> [(clicks, key)]; a lone `u` is an undo (no clicks)."""
    out = []
    for part in filter(None, (p.strip() for p in text.split(";"))):
        toks = part.split()
        if toks == ["u"]:
            out.append(([], "u"))
            continue
        if len(toks) != 4:
            raise LabelError(f"grasp {part!r}: expected three u,v clicks and g or b")
        try:
            clicks = [tuple(float(v) for v in t.split(",")) for t in toks[:3]]
        except ValueError:
            raise LabelError(f"grasp {part!r}: clicks are u,v numbers") from None
        if any(len(c) != 2 for c in clicks):
            raise LabelError(f"grasp {part!r}: clicks are u,v pairs")
        out.append(([(c[0], c[1]) for c in clicks], toks[3]))
    return out


def apply_events(
    lab: Labeller, session: Session, events: list[tuple[list[tuple[float, float]], str]]
) -> None:
    for clicks, key in events:
        if key == "u":
            log.info("undo: %s", "removed the last grasp" if session.undo() else "nothing to undo")
            continue
        session.add(lab.record(clicks, key))
        log.info("grasp %d labelled %s", len(session.records), key)


def lcm_events(count: int, timeout_s: float) -> list[tuple[list[tuple[float, float]], str]]:
    """Read `count` grasps (or undos) from click_t on BRACE_CLICKS."""
    import select

    import lcm

    from brace import click_t

    events: list[tuple[list[tuple[float, float]], str]] = []
    pending: list[tuple[float, float]] = []

    def on_click(_channel: str, data: bytes) -> None:
        msg = click_t.decode(data)
        if msg.key == "u":
            pending.clear()
            events.append(([], "u"))
            return
        pending.append((msg.u, msg.v))
        if msg.key in ("g", "b") and len(pending) >= 3:
            events.append((pending[-3:], msg.key))
            pending.clear()

    lc = lcm.LCM()
    sub = lc.subscribe("BRACE_CLICKS", on_click)
    try:
        while len(events) < count:
            ready, _, _ = select.select([lc.fileno()], [], [], timeout_s)
            if not ready:
                raise LabelError(
                    f"no click on BRACE_CLICKS for {timeout_s:.0f} s ({len(events)} of {count} grasps)"
                )
            lc.handle()
    finally:
        lc.unsubscribe(sub)
    return events


WINDOW_TITLE = "brace-label: 3 clicks, then g/b; u undo, r reset, q quit"


def draw(lab: Labeller, session: Session, clicks: list[tuple[float, float]]) -> np.ndarray:
    """The labelling view, RGB: the scene, its outlines, the clicks so far, the count labelled."""
    import cv2

    img = lab.image.copy()
    for c in lab.contours.values():
        cv2.polylines(img, [c.points_px.astype(np.int32)], True, (255, 200, 0), 1)
    for k, (u, v) in enumerate(clicks):
        cv2.circle(img, (int(u), int(v)), 5, (255, 0, 0) if k < 2 else (0, 0, 255), -1)
    cv2.putText(
        img, f"{len(session.records)} labelled", (10, 25), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2
    )
    return img


def interactive(lab: Labeller, session: Session) -> None:  # pragma: no cover - needs a display
    """A Tk window (the venv's OpenCV is the headless wheel; its GUI wheel would put its own Qt into
    the environment of every program started from Python)."""
    import tkinter as tk

    clicks: list[tuple[float, float]] = []
    root = tk.Tk()
    root.title(WINDOW_TITLE)
    h, w = lab.image.shape[:2]
    canvas = tk.Canvas(root, width=w, height=h, highlightthickness=0, borderwidth=0)
    canvas.pack()
    photo = tk.PhotoImage(width=w, height=h)
    canvas.create_image(0, 0, image=photo, anchor="nw")

    def show() -> None:
        rgb = draw(lab, session, clicks)
        photo.configure(data=b"P6 %d %d 255 " % (w, h) + rgb.tobytes(), format="ppm")

    def on_click(ev: tk.Event) -> None:
        if len(clicks) < 3:
            clicks.append((float(ev.x), float(ev.y)))
            show()

    def on_key(ev: tk.Event) -> None:
        key = ev.char
        if key == "q":
            root.destroy()
            return
        if key == "r":
            clicks.clear()
        elif key == "u":
            session.undo()
        elif key in ("g", "b") and len(clicks) == 3:
            try:
                session.add(lab.record(clicks, key))
            except LabelError as e:
                log.warning("%s", e)
            clicks.clear()
        show()

    canvas.bind("<Button-1>", on_click)
    root.bind("<Key>", on_key)
    show()
    root.mainloop()


def has_display() -> bool:
    if not os.environ.get("DISPLAY"):
        return False
    try:
        import tkinter  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="brace-label", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "scene", type=Path, help="scene folder (image.png or image.jpg, fov.png, labels.png, scene.json)"
    )
    p.add_argument(
        "-o", "--out", type=Path, required=True, help="libsvm dataset to append to (resumed if it exists)"
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--clicks", help='non-interactive: "u,v u,v u,v g; ...; u" (u alone = undo)')
    g.add_argument(
        "--lcm", type=int, metavar="N", help="non-interactive: N grasps from BRACE_CLICKS (click_t)"
    )
    p.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for a click with --lcm (30)")
    p.add_argument("-v", "--verbose", action="store_true")
    a = p.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if a.verbose else logging.WARNING, format="brace-label: %(message)s"
    )
    try:
        lab = Labeller(a.scene)
        session = Session.resume(a.out, lab.scene.id)
        if a.clicks is not None:
            apply_events(lab, session, parse_clicks(a.clicks))
        elif a.lcm is not None:
            apply_events(lab, session, lcm_events(a.lcm, a.timeout))
        elif has_display():
            interactive(lab, session)
        else:
            print(
                "brace: error: no display (DISPLAY unset, or Python without tkinter: apt install python3-tk); use --clicks or --lcm",
                file=sys.stderr,
            )
            return 2
    except LabelError as e:
        print(
            f"brace: error: {e}; click within {MAX_CLICK_DISTANCE_PX:.0f} px of an outline", file=sys.stderr
        )
        return 1
    except OSError as e:
        print(f"brace: error: {e.filename or ''} ({e.strerror}); check the paths", file=sys.stderr)
        return 1
    print(f"{a.out}: {len(session.records)} grasps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
