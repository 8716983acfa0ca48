# row_state_machine_node private parameters (loaded into ~). Units in brackets.
# Husky: husky_velocity_controller stops after 0.25 s without a command and twist_mux inputs time
# out after 0.5 s, so cmd_vel is published at `rate` (>= 10 Hz) in every state. Times are ROS time
# (sim time under /use_sim_time); a row's age is now - its image stamp (CropRow header.stamp).

# Publication rate of cmd_vel and row_state (ROS time; sim time under /use_sim_time). [Hz, 10 .. 1000]
rate: 30.0
# Watchdog: no fresh crop_row (by image stamp) for longer -> SAFE_STOP (zero twist). [s, (0, 5]]
row_timeout: 0.3
# Watchdog while FOLLOWING: no cmd_vel_follow for longer -> SAFE_STOP. [s, (0, 5]]
follow_timeout: 0.5
# Watchdog while FOLLOWING: no good row (by image stamp) for longer -> SAFE_STOP; the follow twist
# is held this long. [s, 0 .. 10]
invalid_grace: 0.3
# A crop_row whose image stamp is older (or newer) than this on arrival is stale: not good. [s, (0, 5]]
max_age: 0.25
# A row counts as good when fresh, valid, not from the scan's fallback anchor (shifts 3) and its
# confidence is at least this (measured, docs/control.md). [dimensionless, 0 .. 1]
min_confidence: 0.1
# Share of good rows among the crop_rows of the last good_window: below stop_share -> SAFE_STOP;
# full speed from full_share, linearly slower down to zero at stop_share.
good_window: 1.0   # [s, (0, 10]]
stop_share: 0.5    # [dimensionless, 0 .. 1]
full_share: 0.8    # [dimensionless, stop_share .. 1]
# Consecutive good rows to go WAITING -> FOLLOWING. [frames, >= 1]
acquire_frames: 3
# Consecutive good rows to go SAFE_STOP -> FOLLOWING. [frames, >= 1]
recover_frames: 2
# Consecutive fresh rows with the filtered end of row in the exit band to start EXITING (measured,
# docs/control.md). [frames, >= 1]
exit_confirm_frames: 3
# The scan puts the end of row in the exit band when every anchor band fails (shifts 3): such
# end-of-row frames right after good rows with the end in view (shifts >= 1) hold the follow twist
# up to this long after the last good row while the end of row is confirmed. [s, 0 .. 5]
end_hold: 1.0
# Consecutive good full-length rows (shifts 0, no EOR) while EXITING -> back to FOLLOWING: a false
# end of row. [frames, >= 1]
abort_frames: 3
# Exit band [start, end] of the filtered end of row; [0.4, 0.6] = [2h, 3h]. [fraction of H = 512 px]
eor_band_start: 0.4
eor_band_end: 0.6
# omega_EOR = mean follow omega over this window before the exit (0: the last command, as the
# paper; averaging cuts the exit's heading error under detection noise, docs/control.md). [s, 0 .. 10]
eor_omega_window: 1.0
# Exit manoeuvre omega(t) = omega_EOR * exp(-exit_decay * t), v unchanged, HALTED after
# exit_distance (wheel odometry `odom` while fresh, else v*t) or exit_duration, whichever first.
exit_decay: 0.01      # [1/s, 0 .. 10]
exit_duration: 20.0   # T_e [s, (0, 600]]
exit_distance: 3.0    # [m, (0, 50]]
# Odometry older than this is not used; the exit distance is then v*t. [s, (0, 5]]
odom_timeout: 0.5
# Velocity limits of cmd_vel (Husky caps).
max_v: 1.0       # [m/s, (0, 1.0]]
max_omega: 2.0   # [rad/s, (0, 2.0]]
# crop_row / cmd_vel_follow subscriber queues. [messages, >= 1]
queue_size: 10
# Minimum period between repeated warnings. [s, > 0]
warn_period: 5.0
