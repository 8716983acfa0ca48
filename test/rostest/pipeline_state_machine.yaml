# Overlay on config/row_state_machine.yaml for the pipeline rostest (loaded after it): only the
# keys that change. Wider watchdog timeouts and age limit so that a loaded 2-core test machine
# (frames 0.3 s apart, up to ~0.5 s of segmentation latency) stays FOLLOWING; the fixture images
# are unrelated fields, so the share thresholds are low and two good rows acquire the row (the
# fault rostest, fault_injection.test, runs the defaults).
row_timeout: 1.0       # [s]
follow_timeout: 1.0    # [s]
invalid_grace: 1.0     # [s]
max_age: 1.0           # [s]
min_confidence: 0.0    # [-]
good_window: 2.0       # [s]
stop_share: 0.25       # [-]
full_share: 0.5        # [-]
acquire_frames: 2      # [frames]
