# Held-out: a higher, shallower camera (1.4 m, 25 deg): it sees past the 6 m rows' end.
camera: {mount_height: 1.4, tilt_deg: 25.0, forward: 0.3}
