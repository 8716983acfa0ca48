# Held-out (never tuned on): a low, steep camera (0.9 m, 50 deg) over 0.75 m maize rows.
field: {crop: maize, row_spacing: 0.75}
camera: {mount_height: 0.9, tilt_deg: 50.0}
