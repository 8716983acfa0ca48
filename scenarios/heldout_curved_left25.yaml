# Held-out: rows curving left on a 25 m radius, 8 m long, wet soil, sparse weeds.
field: {curvature_radius: 25.0, row_length: 8.0, soil: wet, weed_density: 5.0}
