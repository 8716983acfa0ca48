# steep_beet_curved
field: {crop: sugar_beet, soil: dark, light: sunny, row_length: 8.0, plant_size: 0.09, curvature_radius: 30.0}
camera: {mount_height: 0.9, tilt_deg: 50.0, forward: 0.4}
