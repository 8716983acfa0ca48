# lower, steeper camera; sugar beet, wet soil
field: {crop: sugar_beet, soil: wet, light: sunny, shadows: true, row_length: 8.0, plant_size: 0.10}
camera: {mount_height: 0.6, tilt_deg: 48.0, forward: 0.45}
