# Held-out (exit on long rows): maize at 0.75 m spacing (as maize.yaml), 12 m rows.
field: {crop: maize, rows: 5, row_spacing: 0.75, plant_spacing: 0.15, plant_size: 0.12,
        soil: dark, light: cloudy, row_length: 12.0}
