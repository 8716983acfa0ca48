# low_maize_wet
field: {crop: maize, soil: wet, light: cloudy, row_length: 8.0, row_spacing: 0.7, plant_spacing: 0.18, plant_size: 0.08, weed_density: 40.0}
camera: {mount_height: 0.8, tilt_deg: 54.0, forward: 0.5}
