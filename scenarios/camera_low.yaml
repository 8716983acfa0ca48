# Another camera pose: lower and steeper, further forward; wet soil.
field: {soil: wet}
camera: {mount_height: 0.8, tilt_deg: 42.0, forward: 0.5}
