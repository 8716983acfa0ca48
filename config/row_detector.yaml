# row_detector_node private parameters (loaded into ~). Units in brackets.

# Detector: "exg" = excess-green baseline on the colour `image`; "unet" = U-Net segmentation
# in-process + triangle scan on `image`; "mask" = triangle scan on `crop_row_mask` (mono8 from
# segmentation_node). [string]
detector: exg
# unet: model file (.onnx / model.pt) or folder; "" = the shipped models/unet16/model.onnx. [path]
model: ""
# unet: inference backend "onnx" or "torch". [string]
backend: onnx
# unet: inference threads. [threads, 1..64]
threads: 2
# Input subscriber queue; 1 keeps only the newest frame (live camera). [messages, >= 1]
queue_size: 1
# Publish the `overlay` debug image (only computed while someone subscribes). [bool]
publish_overlay: true
# Minimum period between repeated warnings about bad input. [s, > 0]
warn_period: 5.0

# Triangle scan (detectors "unet" and "mask"), scan space 512 x 512:
# Minimum best column sum of the anchor ROI for a valid anchor. [mask px of a 0/1 mask, >= 0]
anchor_threshold: 40.0
# Anchor ROI height s as a fraction of the image height (h = s * 512). [fraction, (0, 1/3]]
roi_scale: 0.2
# Maximum number of anchor-ROI shifts n_max. [count, 0..2]
max_shifts: 2
# End-of-row row in the band above the shifted ROI: "edge" (first row reaching half the band's
# largest row sum; measured better by `croprow bench --stage eor`) or "argmax" (the paper). [string]
eor_method: edge
# Anchor candidates: 1 = the paper's argmax column; k > 1 = line-scan from the k strongest
# column-sum peaks and keep the line whose bottom point is nearest the image centre. [count, >= 1]
anchor_peaks: 1
# Refit the scanned row to the mask pixels within this band (weighted least squares); measured
# better on network masks (docs/perception.md); 0 = the paper's scan. [px, >= 0]
refine_px: 4.0

# End-of-row complementary filter EOR_k = a*EOR_(k-1) + (1-a)*EOR_new:
# Weight a of the previous value. [dimensionless, [0, 1)]
eor_alpha: 0.8
# Exit band [start, end] that the filtered EOR must reach; [0.4, 0.6] = [2h, 3h]. [fraction of H]
eor_band_start: 0.4
eor_band_end: 0.6
# Frames without an anchor shift (n = 0) after which the filter forgets its value. [frames, >= 1]
eor_reset_after: 5

# Row tracking over frames (croprow_ros1.perception.tracking): the published row is the tracked
# one (the row being followed), raw_* the frame's own scan. [bool]
track: true
# A frame's row continues the track when both its ends lie this close to the track. [scan px, > 0]
track_gate_px: 40.0
