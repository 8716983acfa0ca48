# Held-out (found 2026-12-16, docs/sim.md "Held-out fuzz at seed 15000"): maize at 0.75 m,
# 25 % missing plants, weeds, wet soil, dusk. The network draws the row on past its end over the
# wet headland: at seed 15000 two of four exits came late (0.36 and 1.03 m before the end) on a
# false bend, 16-26 cm after the halt (#9).
field: {crop: maize, row_spacing: 0.75, plant_spacing: 0.15, plant_size: 0.12, gap_fraction: 0.25,
        weed_density: 3.0, soil: wet, light: dusk}
