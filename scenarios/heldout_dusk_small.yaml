# Held-out: dusk light, small plants (early growth), 0.45 m rows.
field: {light: dusk, plant_size: 0.05, row_spacing: 0.45}
