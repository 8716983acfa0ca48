# low_beet_dusk
field: {crop: sugar_beet, soil: bright, light: dusk, row_length: 8.0, plant_size: 0.12, gap_fraction: 0.15, row_spacing: 0.45}
camera: {mount_height: 0.55, tilt_deg: 52.0, forward: 0.5}
