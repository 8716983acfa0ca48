# Held-out (exit at speed): 1 m/s, actuation noise on omega, 0.15 s latency, 10 m rows.
field: {row_length: 10.0}
robot: {v: 1.0, omega_noise: 0.05, latency: 0.15}
