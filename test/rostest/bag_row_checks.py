"""Shared by the bag-replay checkers (check_pipeline.py, check_row_detector.py): the private
parameters that describe the replayed fixture bag, the image / CropRow recorders and the tests
both make of the rows (one per image with its stamp, the golden rows, the valid share)."""

import os

import rospy
from golden_check import golden_mismatches


class BagRowChecks:
    """Mixin of a unittest.TestCase whose setUpClass calls ``read_bag_params`` and subscribes
    ``_on_image`` / ``_on_row``. ``cls.events`` (if the class has it) also gets ('row', msg)."""

    @classmethod
    def read_bag_params(cls, min_valid_share: float) -> None:
        """~image_dir (its image count is the expected number of frames), ~golden,
        ~golden_key, ~golden_tol_deg, ~golden_tol_px, ~min_valid_share."""
        get = rospy.get_param
        cls.image_dir = get('~image_dir')
        cls.expected = len([f for f in os.listdir(cls.image_dir)
                            if f.lower().endswith(('.jpg', '.jpeg', '.png'))])
        cls.golden, cls.golden_key = get('~golden'), get('~golden_key')
        cls.tol_deg, cls.tol_px = float(get('~golden_tol_deg')), float(get('~golden_tol_px'))
        cls.min_valid_share = float(get('~min_valid_share', min_valid_share))
        cls.image_stamps, cls.rows = [], []

    @classmethod
    def _on_image(cls, msg):
        with cls.lock:
            cls.image_stamps.append(msg.header.stamp.to_nsec())

    @classmethod
    def _on_row(cls, msg):
        with cls.lock:
            cls.rows.append(msg)
            if hasattr(cls, 'events'):
                cls.events.append(('row', msg))

    def test_one_crop_row_per_image_with_its_stamp(self):
        self.assertEqual(len(self.image_stamps), self.expected,
                         'the bag did not deliver every fixture image')
        self.assertEqual(len(self.rows), self.expected)
        self.assertEqual(sorted(r.header.stamp.to_nsec() for r in self.rows),
                         sorted(self.image_stamps))
        for r in self.rows:
            self.assertEqual((r.width, r.height), (512, 512))

    def test_rows_are_the_golden_rows(self):
        if not self.golden:
            self.skipTest('no golden rows given (another model: golden:="")')
        with self.lock:
            bad = golden_mismatches(self.rows, self.image_stamps, self.image_dir, self.golden,
                                    self.golden_key, self.tol_deg, self.tol_px)
        self.assertFalse(bad, 'rows off their golden values:\n' + '\n'.join(bad))

    def test_valid_share(self):
        self.assertTrue(self.rows)
        share = sum(r.valid for r in self.rows) / float(len(self.rows))
        print(f'{type(self).__name__}: {len(self.rows)} rows, valid share {share:.2f}', flush=True)
        self.assertGreaterEqual(share, self.min_valid_share,
                                f'only {share:.2f} of the detections are valid')
