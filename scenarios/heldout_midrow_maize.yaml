# Held-out (never tuned on): a start 4.5 m into 7 m maize rows (0.75 m apart): about 1 m of
# row is followed before the exit (a short span for the exit line).
field: {crop: maize, row_spacing: 0.75, row_length: 7.0}
start: {along: 4.5, lateral: [-0.05, 0.05], heading_deg: [-4.0, 4.0]}
