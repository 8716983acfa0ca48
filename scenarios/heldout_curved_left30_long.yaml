# Held-out (exit on a long bend): rows curving left on a 30 m radius, 12 m long, cloudy.
field: {curvature_radius: 30.0, row_length: 12.0, light: cloudy}
