# low_beet_res
field: {crop: sugar_beet, soil: residue, light: sunny, row_length: 8.0, plant_size: 0.05, row_spacing: 0.55}
camera: {mount_height: 0.75, tilt_deg: 50.0, forward: 0.4}
