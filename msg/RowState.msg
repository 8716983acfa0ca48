# State of the row-end state machine (follow the row, leave it at its end, turn into the next
# row of the field plan and re-acquire it, halt after the last).

# Stamp of the state machine's update; frame_id is unused.
std_msgs/Header header

# Values of state:
uint8 WAITING=0     # no valid row yet (or input stale before the first follow): zero twist,
                    # or the acquisition turn-in on the spot towards a row seen, not confirmed
uint8 FOLLOWING=1   # following the row with the controller's twist
uint8 EXITING=2     # end of row reached: exit manoeuvre omega = omega_EOR * exp(-lambda * t)
uint8 HALTED=3      # exit finished after the plan's last row (or a turn that could not be
                    # driven or re-acquired: see reason): zero twist
uint8 SAFE_STOP=4   # watchdog: input stale or invalid for too long: zero twist
uint8 TURNING=5     # headland turn into the next row of the field plan, on wheel odometry
uint8 ACQUIRING=6   # slowly into the next row until the scan finds it, consistent and aligned

uint8 state
# Name of the state (WAITING, FOLLOWING, EXITING, HALTED, SAFE_STOP, TURNING or ACQUIRING).
string state_name
# Time spent in the current state: seconds.
float64 time_in_state
# Human-readable reason of the last transition (e.g. "filtered EOR 300 px in band [204, 307]").
string reason
