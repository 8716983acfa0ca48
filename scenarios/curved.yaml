# Rows curving right on a 25 m radius, crop residue, shadows.
field: {curvature_radius: -25.0, soil: residue, shadows: true, row_length: 8.0}
