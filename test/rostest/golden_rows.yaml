# Golden rows per fixture image: [heading_error_deg, bottom_x (scan px)], from
# test/rostest/golden_rows.py (the node cores offline). exg: row_detector_bag.test;
# pipeline: pipeline_bag.test (segmentation -> mono8 mask -> row_detector mask);
# pipeline_jpeg: the same from the JPEG frames of pipeline_compressed_bag.test.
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
pipeline_jpeg:
  0.jpg: [3.562, 312.88]
  123.jpg: [2.973, 322.88]
  160.jpg: [-0.62, 224.68]
  17.jpg: [-1.423, 271.52]
  201.jpg: [1.605, 296.24]
  249.jpg: [5.304, 325.46]
  42.jpg: [3.794, 294.08]
  88.jpg: [-2.227, 240.09]
