# State of the row-end state machine (follow the row, leave it at its end, halt).

# Stamp of the state machine's update; frame_id is unused.
std_msgs/Header header

# Values of state:
uint8 WAITING=0     # no valid row yet (or input stale before the first follow): zero twist
uint8 FOLLOWING=1   # following the row with the controller's twist
uint8 EXITING=2     # end of row reached: exit manoeuvre omega = omega_EOR * exp(-lambda * t)
uint8 HALTED=3      # exit manoeuvre finished (t >= T_e): zero twist
uint8 SAFE_STOP=4   # watchdog: input stale or invalid for too long: zero twist

uint8 state
# Name of the state (WAITING, FOLLOWING, EXITING, HALTED or SAFE_STOP).
string state_name
# Time spent in the current state: seconds.
float64 time_in_state
# Human-readable reason of the last transition (e.g. "filtered EOR 300 px in band [204, 307]").
string reason
