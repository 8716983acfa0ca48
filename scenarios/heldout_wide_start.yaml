# Held-out (never tuned on): start headings up to +-25 deg under a cloudy sky.
field: {light: cloudy}
start: {lateral: [-0.2, 0.2], heading_deg: [-25.0, 25.0]}
