# Overlay on config/row_state_machine.yaml for the simulator rostest (loaded after it): only the
# keys that change. T_e = 6 s: 3 m at 0.5 m/s past the exit's start, the Husky is then clear of
# the row. Wider watchdog timeouts for a loaded 2-core test machine.
exit_duration: 6.0     # [s]
row_timeout: 1.0       # [s]
invalid_grace: 1.0     # [s]
