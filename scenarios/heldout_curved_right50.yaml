# Held-out: rows curving right on a 50 m radius, 8 m long, bright soil, shadows.
field: {curvature_radius: -50.0, row_length: 8.0, shadows: true}
