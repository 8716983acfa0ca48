# Maize at 0.75 m row spacing, larger plants, dark soil, cloudy.
field: {crop: maize, rows: 5, row_spacing: 0.75, plant_spacing: 0.15, plant_size: 0.12,
        soil: dark, light: cloudy}
