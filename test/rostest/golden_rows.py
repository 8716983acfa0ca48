#!/usr/bin/env python3
"""Golden rows of the bag-replay rostests: per fixture image, the heading (deg) and bottom x
(scan px) that the nodes' cores compute offline from the same frames.

    test/rostest/golden_rows.py --write    # regenerate test/rostest/golden_rows.yaml

The rostests (check_row_detector.py, check_pipeline.py) compare each replayed CropRow with its
image's golden row within a tolerance (robot_localization's bag tests check final poses the same
way), so a change of the scan, the EOR filter, the model or the message path shows up as a
failing frame, not only as a lower valid share. Regenerate only for an intended change, and say
so in the commit.
"""

import argparse
import sys
from pathlib import Path

import cv2
import yaml

from croprow_ros1.nodes.ros_image import numpy_to_image
from croprow_ros1.nodes.row_detector import RowDetector, RowDetectorParams
from croprow_ros1.nodes.segmentation import Segmentation, SegmentationParams

HERE = Path(__file__).resolve().parent
IMAGES = HERE.parents[1] / 'test' / 'fixtures' / 'crdld' / 'image'
GOLDEN = HERE / 'golden_rows.yaml'


def compute() -> dict:
    """{'exg': {image: [heading_error_deg, bottom_x]}, 'pipeline': {...}, 'pipeline_jpeg': {...}}
    (null for an invalid row)."""
    exg = RowDetector(RowDetectorParams(detector='exg', track=False))
    seg = Segmentation(SegmentationParams(threads=1))
    mask = RowDetector(RowDetectorParams(detector='mask', track=False))
    out = {'exg': {}, 'pipeline': {}, 'pipeline_jpeg': {}}
    for path in sorted(IMAGES.glob('*.jpg')):
        bgr = cv2.imread(str(path))
        msg = numpy_to_image(bgr, 'bgr8')
        # the frames as play_fixture_bag.py --compressed jpeg carries them (cv2's default quality)
        jpeg = numpy_to_image(cv2.imdecode(cv2.imencode('.jpg', bgr)[1], cv2.IMREAD_COLOR), 'bgr8')
        for key, det in (('exg', exg.process(msg, False)[0]),
                         ('pipeline', mask.process(numpy_to_image(seg.process(msg), 'mono8'),
                                                   False)[0]),
                         ('pipeline_jpeg', mask.process(numpy_to_image(seg.process(jpeg), 'mono8'),
                                                        False)[0])):
            out[key][path.name] = ([round(det.heading_error_deg, 3), round(det.bottom_x, 2)]
                                   if det.valid else None)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--write', action='store_true')
    args = ap.parse_args(argv)
    golden = compute()
    text = ('# Golden rows per fixture image: [heading_error_deg, bottom_x (scan px)], from\n'
            '# test/rostest/golden_rows.py (the node cores offline). exg: row_detector_bag.test;\n'
            '# pipeline: pipeline_bag.test (segmentation -> mono8 mask -> row_detector mask);\n'
            '# pipeline_jpeg: the same from the JPEG frames of pipeline_compressed_bag.test.\n'
            + yaml.safe_dump(golden, sort_keys=True, default_flow_style=None))
    if args.write:
        GOLDEN.write_text(text)
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
