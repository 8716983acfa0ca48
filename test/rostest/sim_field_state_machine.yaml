# Overlay on config/row_state_machine.yaml for the field rostest (loaded after it): a field plan of
# three rows (serpentine, first turn left), the field's spacing and headland, and wider watchdog
# timeouts for a loaded 2-core test machine.
field_rows: 3
row_step: 1
row_spacing: 0.5       # [m]
headland_depth: 3.0    # [m]
row_timeout: 1.0       # [s]
invalid_grace: 1.0     # [s]
