# Overlay on config/row_state_machine.yaml for the pipeline rostest (loaded after it): only the
# keys that change. Wider watchdog timeouts so that a loaded 2-core test machine (frames 0.3 s
# apart) stays FOLLOWING, and two good rows to acquire the row.
row_timeout: 1.0       # [s]
follow_timeout: 1.0    # [s]
invalid_grace: 1.0     # [s]
acquire_frames: 2      # [frames]
