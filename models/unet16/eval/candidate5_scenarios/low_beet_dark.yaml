# low_beet_dark
field: {crop: sugar_beet, soil: dark, light: cloudy, row_length: 8.0, plant_size: 0.07, weed_density: 10.0}
camera: {mount_height: 0.7, tilt_deg: 44.0, forward: 0.4}
