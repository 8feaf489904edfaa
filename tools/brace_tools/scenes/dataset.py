"""Grasp datasets in libsvm format: one grasp per line, `<label> 1:<f1> 2:<f2> ... 9:<f9>`.

Labels are +1 (good) and -1 (bad); indices start at 1 and increase; values are written with 6
decimals so files are byte-identical across runs. A companion JSON file (same stem, `.json`) holds one
record per line of the .svm file (scene, objects, contacts, epsilon) for tracing a label back. The
extended dataset (`<stem>_extended.svm`, 15 features) has the same lines in the same order.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .scene_io import write_json_atomic, write_text_atomic


class LibsvmFormatError(ValueError):
    """A line of a libsvm file does not parse."""


@dataclass
class GraspRecord:
    scene: str
    fingers: str  # object the two fingers are on
    fingers_id: int
    third: str  # object of the third contact
    third_id: int
    contacts_mm: np.ndarray  # 3 x 2 true contact points (table mm)
    epsilon: float
    label: int
    features: np.ndarray  # 9 features from the image contours
    extended: np.ndarray | None = None  # the 6 extended features f10..f15 (features.extended_features)

    def to_json(self) -> dict:
        return {
            "scene": self.scene,
            "fingers": self.fingers,
            "fingers_id": self.fingers_id,
            "third": self.third,
            "third_id": self.third_id,
            "contacts_mm": [[round(float(v), 4) for v in p] for p in self.contacts_mm],
            "epsilon": round(float(self.epsilon), 6),
            "label": self.label,
        }


def format_line(label: int, feats: np.ndarray) -> str:
    if label not in (1, -1):
        raise ValueError("libsvm labels here are +1 or -1")
    vals = " ".join(f"{i}:{float(v):.6f}" for i, v in enumerate(feats, start=1))
    return f"{label:+d} {vals}"


def write_dataset(path: Path, records: list[GraspRecord], meta: dict) -> None:
    """Write path (.svm) and its companion .json atomically."""
    path = Path(path)
    text = "".join(format_line(r.label, r.features) + "\n" for r in records)
    write_text_atomic(path, text)
    write_json_atomic(
        path.with_suffix(".json"), {"version": 1, **meta, "records": [r.to_json() for r in records]}
    )


def write_extended(path: Path, records: list[GraspRecord]) -> None:
    """Write path (.svm) with the 15 extended features (9 base + 6) of records, line for line."""
    if any(r.extended is None for r in records):
        raise ValueError("a record has no extended features")
    text = "".join(format_line(r.label, np.concatenate([r.features, r.extended])) + "\n" for r in records)
    write_text_atomic(Path(path), text)


def parse_line(line: str) -> tuple[int, dict[int, float]]:
    """(label, {index: value}) of one libsvm line."""
    parts = line.split()
    if not parts:
        raise LibsvmFormatError("empty line")
    try:
        label = int(float(parts[0]))
    except ValueError:
        raise LibsvmFormatError(f"bad label {parts[0]!r}") from None
    feats: dict[int, float] = {}
    last = 0
    for tok in parts[1:]:
        idx, sep, val = tok.partition(":")
        if not sep:
            raise LibsvmFormatError(f"bad token {tok!r}")
        try:
            i, v = int(idx), float(val)
        except ValueError:
            raise LibsvmFormatError(f"bad token {tok!r}") from None
        if i <= last:
            raise LibsvmFormatError(f"indices must increase ({tok!r})")
        feats[i] = v
        last = i
    return label, feats


def read_dataset(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(labels N, features N x max index) of a libsvm file; missing entries are 0."""
    rows = [parse_line(ln) for ln in Path(path).read_text(encoding="utf-8").splitlines() if ln.strip()]
    width = max((max(f) for _, f in rows if f), default=0)
    x = np.zeros((len(rows), width))
    for k, (_, f) in enumerate(rows):
        for i, v in f.items():
            x[k, i - 1] = v
    return np.array([lab for lab, _ in rows], dtype=int), x
