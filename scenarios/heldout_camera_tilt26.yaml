# Held-out (never tuned on): a shallow camera (1.2 m, 26 deg, forward 0.35) on dark soil: the
# rows' end is in view from the start of a 6 m row.
field: {soil: dark}
camera: {mount_height: 1.2, tilt_deg: 26.0, forward: 0.35}
