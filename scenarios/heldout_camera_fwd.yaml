# Held-out (never tuned on): a mid-height camera, steeper than the default, mounted nearer
# base_link (1.2 m, 30 deg, forward 0.2 m); the rows' end comes into view about 4 m ahead.
camera: {mount_height: 1.2, tilt_deg: 30.0, forward: 0.2}
