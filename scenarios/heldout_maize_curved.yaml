# Held-out: maize at 0.75 m on rows curving right on a 25 m radius, dark soil.
field: {crop: maize, rows: 5, row_spacing: 0.75, plant_spacing: 0.15, plant_size: 0.12,
        soil: dark, curvature_radius: -25.0, row_length: 8.0}
