# Maize at 0.75 m row spacing for the field plan (croprow sim-eval field): larger plants, dark
# soil, cloudy, 8 m rows and a 3 m headland (the U turn of one row step, r = 0.375 m, needs
# about 1.5 m of it).
field: {crop: maize, rows: 8, row_spacing: 0.75, row_length: 8.0, plant_spacing: 0.15,
        plant_size: 0.12, soil: dark, light: cloudy, headland: 3.0}
