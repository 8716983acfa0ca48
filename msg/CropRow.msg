# The central crop row detected in one camera frame (croprow_ros1.detection.RowDetection).
#
# All image coordinates are in the scan space: the crop-row mask resized to width x height
# (512 x 512 by default) pixels, x to the right, y down, origin at the top-left corner.
# Fields that have no value (valid == false, or no end of row) are NaN.

# Stamp and frame of the camera image this detection was computed from (copied unchanged).
std_msgs/Header header

# true when a row was found; when false every geometric field below is NaN.
bool valid

# Anchor point A of the row (on the top edge of the anchor ROI), scan-space pixels.
float32 anchor_x
float32 anchor_y
# Bottom point P_r of the row (on the bottom edge of the image), scan-space pixels.
float32 bottom_x
float32 bottom_y

# Heading error: signed angle between the row A->P_r and the image vertical,
# positive when P_r lies right of A. Radians and the same value in degrees.
float32 heading_error_rad
float32 heading_error_deg
# Lateral offset dP = P_r.x - width/2: signed, pixels (positive: row bottom right of centre).
float32 lateral_offset_px
# Lateral offset divided by width/2 and clipped to [-1, 1]: dimensionless.
float32 lateral_offset_norm

# Number of anchor-ROI shifts n: 0, 1 or 2 (n >= 1: the row ahead ends inside the image);
# 3 when every anchor band failed (the rows ahead have ended; valid is then false: no row
# to steer by, unless the scan was asked for the paper's scoring convention).
uint8 shifts

# End of row reached: true when the filtered end-of-row row lies in the exit band
# (default [2h, 3h] = [0.4 H, 0.6 H]), i.e. the exit manoeuvre should start.
bool eor_detected
# Image row y where the crop rows stop: from this frame's end-of-row scan (raw, NaN when n = 0)
# and after the complementary filter EOR_k = a*EOR_(k-1) + (1-a)*EOR_raw (filtered, NaN when
# the filter holds no value), scan-space pixels.
float32 eor_raw
float32 eor_filtered

# Scan scores: best anchor-ROI column sum and best A->P line sum, in mask units
# (sum of 0/1 mask pixels, or of probabilities in [0, 1]).
float32 anchor_score
float32 line_score
# Detection confidence in [0, 1] (0 when invalid): dimensionless.
float32 confidence

# Row tracking over frames (croprow_ros1.perception.tracking). The row above (valid, anchor,
# bottom, heading, offset, confidence) is the TRACKED row: the row being followed, kept from
# frame to frame by a gated filter; it is what the controller steers by. tracked: true when
# that row continues the followed row's track. raw_*: this frame's own triangle scan (NaN /
# false when it found no row), for debugging and evaluation.
bool tracked
bool raw_valid
float32 raw_anchor_x
float32 raw_bottom_x

# Scan-space size in pixels (normally 512 x 512).
uint32 width
uint32 height
