# Held-out: rows curving left on a 50 m radius, 10 m long, dark soil, cloudy.
field: {curvature_radius: 50.0, row_length: 10.0, soil: dark, light: cloudy}
