# row_detector_node private parameters (loaded into ~). Units in brackets.

# Detector: "exg" = excess-green baseline on the colour `image`; "mask" = triangle scan on
# `crop_row_mask` (mono8 from the segmentation node). [string]
detector: exg
# Input subscriber queue; 1 keeps only the newest frame (live camera). [messages, >= 1]
queue_size: 1
# Publish the `overlay` debug image (only computed while someone subscribes). [bool]
publish_overlay: true
# Minimum period between repeated warnings about bad input. [s, > 0]
warn_period: 5.0

# Triangle scan (detector "mask"), scan space 512 x 512:
# Minimum best column sum of the anchor ROI for a valid anchor. [mask px of a 0/1 mask, >= 0]
anchor_threshold: 40.0
# Anchor ROI height s as a fraction of the image height (h = s * 512). [fraction, (0, 1/3]]
roi_scale: 0.2
# Maximum number of anchor-ROI shifts n_max. [count, 0..2]
max_shifts: 2

# End-of-row complementary filter EOR_k = a*EOR_(k-1) + (1-a)*EOR_new:
# Weight a of the previous value. [dimensionless, [0, 1)]
eor_alpha: 0.8
# Exit band [start, end] that the filtered EOR must reach; [0.4, 0.6] = [2h, 3h]. [fraction of H]
eor_band_start: 0.4
eor_band_end: 0.6
# Frames without an anchor shift (n = 0) after which the filter forgets its value. [frames, >= 1]
eor_reset_after: 5
