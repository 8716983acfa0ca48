# Held-out (exit on a tight bend): rows curving left on a 15 m radius, 8 m long, dark soil.
field: {curvature_radius: 15.0, row_length: 8.0, soil: dark}
