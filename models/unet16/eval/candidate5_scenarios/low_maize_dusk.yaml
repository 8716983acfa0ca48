# low_maize_dusk
field: {crop: maize, soil: residue, light: dusk, row_length: 8.0, row_spacing: 0.65, plant_spacing: 0.14, plant_size: 0.15, gap_fraction: 0.3}
camera: {mount_height: 0.5, tilt_deg: 42.0, forward: 0.45}
