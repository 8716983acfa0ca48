# low_maize_bright
field: {crop: maize, soil: bright, light: sunny, shadows: true, row_length: 8.0, row_spacing: 0.75, plant_spacing: 0.15, plant_size: 0.12}
camera: {mount_height: 0.65, tilt_deg: 46.0, forward: 0.45}
