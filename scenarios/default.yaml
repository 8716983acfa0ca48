# The paper's setting (= the built-in defaults): straight 6 m sugar-beet rows.
field: {crop: sugar_beet, rows: 7, row_spacing: 0.5, row_length: 6.0, curvature_radius: .inf,
        plant_spacing: 0.2, plant_size: 0.08, gap_fraction: 0.0, weed_density: 0.0,
        soil: bright, light: sunny, shadows: false}
camera: {width: 640, height: 480, fx: 615.0, fy: 615.0, mount_height: 1.0, tilt_deg: 35.0, forward: 0.4}
robot: {v: 0.5, omega_noise: 0.0, latency: 0.066}
start: {lateral: [-0.2, 0.2], heading_deg: [-20.0, 20.0]}
