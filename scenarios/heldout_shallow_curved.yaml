# Held-out (never tuned on): a shallow camera (1.3 m, 24 deg) on 8 m rows bending right (R 20 m).
field: {curvature_radius: -20.0, row_length: 8.0}
camera: {mount_height: 1.3, tilt_deg: 24.0}
