# row_state_machine parameters of the pipeline rostest: config/row_state_machine.yaml with wider
# watchdog timeouts and age limit, so that a loaded 2-core test machine (frames 0.3 s apart, up to
# ~0.5 s of segmentation latency) stays FOLLOWING; the fixture images are unrelated fields, so the
# share thresholds are low (the fault rostest, fault_injection.test, runs the defaults).
rate: 20.0             # [Hz]
row_timeout: 1.0       # [s]
follow_timeout: 1.0    # [s]
invalid_grace: 1.0     # [s]
max_age: 1.0           # [s]
min_confidence: 0.0    # [-]
good_window: 2.0       # [s]
stop_share: 0.25       # [-]
full_share: 0.5        # [-]
acquire_frames: 2      # [frames]
recover_frames: 2      # [frames]
exit_confirm_frames: 1 # [frames]
eor_band_start: 0.4    # [fraction of H]
eor_band_end: 0.6      # [fraction of H]
exit_decay: 0.01       # [1/s]
exit_duration: 20.0    # [s]
max_v: 1.0             # [m/s]
max_omega: 2.0         # [rad/s]
