"""CRDLD data classes (paper Table II, reference/classes.csv) and field variations a-k."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

__all__ = [
    "CROPS",
    "PAPER_BASELINE_EPS",
    "PAPER_BASELINE_FAILURES",
    "PAPER_EPS_CROP",
    "PAPER_EPS_OVERALL",
    "PAPER_EPS_VARIATION",
    "VARIATIONS",
    "VARIATION_IDS",
    "DataClass",
    "class_of_index",
    "get_class",
    "load_classes",
]

CLASSES_CSV = Path(__file__).resolve().parent / "data" / "classes.csv"

#: field variation id -> name (docs/requirements.md, paper Table I)
VARIATIONS: dict[str, str] = {
    "a": "horizontal shadow",
    "b": "front shadow",
    "c": "small crops",
    "d": "large crops",
    "e": "sparse weed",
    "f": "dense weed",
    "g": "sunny",
    "h": "cloudy",
    "i": "discontinuities",
    "j": "slope / curve",
    "k": "tyre tracks",
}
VARIATION_IDS: tuple[str, ...] = tuple(VARIATIONS)

#: the paper's epsilon per field variation, percent (Table "Crop Row Detection Performance")
PAPER_EPS_VARIATION: dict[str, float] = {
    "a": 83.88, "b": 91.32, "c": 88.06, "d": 90.41, "e": 91.25, "f": 87.24,
    "g": 88.74, "h": 90.10, "i": 87.79, "j": 88.67, "k": 89.69,
}
PAPER_EPS_OVERALL = 90.25
PAPER_EPS_CROP: dict[str, float] = {"sugar_beet": 87.7, "maize": 92.8}
PAPER_BASELINE_EPS = 52.6
PAPER_BASELINE_FAILURES = 0.104
CROPS: tuple[str, ...] = ("sugar_beet", "maize")


@dataclass(frozen=True)
class DataClass:
    id: int
    crop: str
    categories: tuple[str, ...]

    @property
    def label(self) -> str:
        return " ".join(self.categories)


@lru_cache(maxsize=None)  # functools.cache is 3.9+
def load_classes(path: str | None = None) -> dict[int, DataClass]:
    """class id -> DataClass, from croprow_ros1/data/classes.csv (or ``path``)."""
    p = Path(path) if path else CLASSES_CSV
    out: dict[int, DataClass] = {}
    with open(p, newline="") as f:
        for row in csv.DictReader(f):
            cats = tuple(row["categories"].split())
            bad = [c for c in cats if c not in VARIATIONS]
            if bad:
                raise ValueError(f"{p}: class {row['class']} has unknown categories {bad}")
            cid = int(row["class"])
            out[cid] = DataClass(id=cid, crop=row["crop"].strip(), categories=cats)
    return out


def get_class(cid: int) -> DataClass:
    classes = load_classes()
    if cid not in classes:
        raise KeyError(f"no data class {cid} (classes are 1..{max(classes)})")
    return classes[cid]


def class_of_index(i: int, k: int) -> int:
    """Class of image index i when the set holds k images per class in order (v2.1 test: k=10)."""
    if k <= 0:
        raise ValueError("images per class must be positive")
    return i // k + 1

