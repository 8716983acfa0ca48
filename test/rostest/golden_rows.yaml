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
  0.jpg: [3.989, 315.75]
  123.jpg: [3.737, 329.01]
  160.jpg: [-0.584, 224.92]
  17.jpg: [-1.447, 271.35]
  201.jpg: [2.069, 299.29]
  249.jpg: [5.171, 324.36]
  42.jpg: [4.024, 296.16]
  88.jpg: [-2.457, 238.05]
pipeline_jpeg:
  0.jpg: [3.884, 314.87]
  123.jpg: [3.625, 328.08]
  160.jpg: [-0.574, 224.96]
  17.jpg: [-1.44, 271.36]
  201.jpg: [2.055, 299.18]
  249.jpg: [5.17, 324.41]
  42.jpg: [4.019, 296.09]
  88.jpg: [-2.472, 238.0]
