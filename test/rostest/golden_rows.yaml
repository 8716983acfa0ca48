# Golden rows per fixture image: [heading_error_deg, bottom_x (scan px)], from
# test/rostest/golden_rows.py (the node cores offline). exg: row_detector_bag.test;
# pipeline: pipeline_bag.test (segmentation -> mono8 mask -> row_detector mask).
exg:
  0.jpg: [0.614, 257.93]
  123.jpg: [32.997, 292.25]
  160.jpg: [0.555, 230.15]
  17.jpg: [16.712, 320.02]
  201.jpg: [-5.341, 260.27]
  249.jpg: [-14.392, 256.19]
  42.jpg: [15.969, 289.35]
  88.jpg: [-18.335, 230.6]
pipeline:
  0.jpg: [3.875, 314.74]
  123.jpg: [2.728, 320.85]
  160.jpg: [-0.71, 223.97]
  17.jpg: [-1.432, 271.47]
  201.jpg: [1.731, 297.22]
  249.jpg: [5.297, 325.41]
  42.jpg: [3.807, 294.22]
  88.jpg: [-2.123, 240.89]
