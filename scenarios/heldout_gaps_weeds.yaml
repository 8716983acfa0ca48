# Held-out: 30 % missing plants, dense weeds, sunny with shadows, residue soil.
field: {gap_fraction: 0.3, weed_density: 30.0, soil: residue, shadows: true}
