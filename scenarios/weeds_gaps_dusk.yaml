# Sparse weeds, 20 % missing plants, dusk light, actuation noise.
field: {weed_density: 15.0, gap_fraction: 0.2, light: dusk}
robot: {omega_noise: 0.05}
