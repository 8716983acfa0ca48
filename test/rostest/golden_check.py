"""Shared by the rostest checkers: compare replayed CropRows with the golden rows per image."""

import math
import re
from pathlib import Path

import yaml


def natural_names(image_dir: str) -> list[str]:
    """Fixture image names in the order play_fixture_bag.py plays them (natural order)."""
    names = [p.name for p in Path(image_dir).iterdir()
             if p.suffix.lower() in ('.jpg', '.jpeg', '.png')]
    return sorted(names, key=lambda n: [int(t) if t.isdigit() else t
                                        for t in re.split(r'(\d+)', n)])


def golden_mismatches(rows, image_stamps, image_dir: str, golden_file: str, key: str,
                      tol_deg: float, tol_px: float) -> list[str]:
    """One line per frame whose CropRow is not its image's golden row within the tolerances
    (frames matched by stamp: the i-th image stamp belongs to the i-th image)."""
    golden = yaml.safe_load(Path(golden_file).read_text())[key]
    names = natural_names(image_dir)
    by_stamp = {stamp: names[i] for i, stamp in enumerate(sorted(image_stamps))}
    bad = []
    for r in rows:
        name = by_stamp.get(r.header.stamp.to_nsec())
        if name is None:
            bad.append(f'a CropRow with an unknown stamp {r.header.stamp.to_nsec()}')
            continue
        want = golden[name]
        if want is None:
            if r.valid:
                bad.append(f'{name}: valid, golden invalid')
            continue
        if not r.valid:
            bad.append(f'{name}: invalid, golden {want}')
            continue
        dth, dx = abs(r.heading_error_deg - want[0]), abs(r.bottom_x - want[1])
        if not (dth <= tol_deg and dx <= tol_px) or math.isnan(dth + dx):
            bad.append(f'{name}: theta {r.heading_error_deg:.3f} deg, bottom x {r.bottom_x:.2f} '
                       f'px; golden {want[0]} deg, {want[1]} px')
    missing = set(golden) - {by_stamp.get(r.header.stamp.to_nsec()) for r in rows}
    bad += [f'{name}: no CropRow' for name in sorted(missing)]
    return bad
