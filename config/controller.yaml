# controller_node private parameters (loaded into ~). Units in brackets.
# Sign convention REP-103: base_link x forward, positive omega turns left.

# Steering law: "ibvs" (ViSP image-based visual servoing) or "p" (the paper's P law). [string]
law: ibvs
# Constant forward speed. [m/s, 0 .. max_v]
v: 0.5
# Velocity limits every twist is clamped to (Husky controller caps: 1.0 m/s, 2.0 rad/s).
max_v: 1.0        # [m/s, (0, 1.0]]
max_omega: 2.0    # [rad/s, (0, 2.0]]

# Paper's P law: omega = p_alpha * (p_w_theta * dtheta + p_w_offset * dP).
p_alpha: -1.6           # gain [rad/s, < 0]
p_w_theta: 1.0          # weight of the heading error dtheta [1/rad, >= 0]
p_w_offset: 0.00390625  # weight of the lateral offset dP (1/256) [1/px, >= 0]

# ViSP IBVS (Cherubini-Chaumette row features X, theta; v imposed):
ibvs_gain: 2.0      # feature convergence rate lambda [1/s, (0, 20]]
ibvs_w_x: 1.0       # weight of the lateral feature X [dimensionless, >= 0]
ibvs_w_theta: 0.1   # weight of the line-angle feature [dimensionless, >= 0; not both 0]
ibvs_y_ref: 511.0   # scan-space image row of the X feature (P_r's row) [px, 0 .. 2048]

# Camera mounting on the robot (intrinsics come from camera_info):
camera_height: 1.0      # optical centre above the ground [m, 0.1 .. 5]
camera_tilt_deg: 35.0   # pitch below the horizontal [deg, (0, 90)]
camera_forward: 0.4     # ahead of base_link (the rotation centre) [m, -2 .. 2]

# ibvs: publish nothing until the first camera_info (true), or start with the nominal D435i
# 640x480 intrinsics (false). [bool]
wait_for_camera_info: true
# For an invalid row publish a zero twist (true), or nothing (false: the state machine holds the
# last twist through short dropouts, then stops). [bool]
publish_on_invalid: false
# crop_row subscriber queue. [messages, >= 1]
queue_size: 1
# Minimum period between repeated warnings. [s, > 0]
warn_period: 5.0
# ibvs: warn, naming the topic, when no camera_info arrived for this long. [s, > 0]
input_timeout: 5.0
