# Overlay on config/row_state_machine.yaml for the field rostest (loaded after it): only what the
# test changes. A field plan of three rows (serpentine, first turn left: the default row_step 1);
# the field's spacing (0.5 m) and headland (3 m, sim_field.yaml) are the defaults' row_spacing and
# headland_depth; wider watchdog timeouts for a loaded 2-core test machine.
field_rows: 3
row_timeout: 1.0       # [s]
invalid_grace: 1.0     # [s]
