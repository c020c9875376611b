# Navigation status, published by navigator_node on /glocdiff/status.

uint8 IDLE=0          # no goal
uint8 NAVIGATING=1    # driving towards the goal
uint8 RECOVERING=2    # after a collision: turning 45 degrees before re-predicting
uint8 SUCCEEDED=3     # within the goal tolerance
uint8 FAILED=4        # aborted; see message
uint8 CANCELED=5      # canceled by the client
uint8 HOLDING=6       # localization lost: stopped, the goal kept until the pose is good again

# stamp: time of this status; frame_id: "map".
std_msgs/Header header

# One of the constants above.
uint8 state

# Human-readable detail (the failure reason when state is FAILED).
string message

# Current goal, map frame (all zeros when IDLE).
geometry_msgs/PoseStamped goal

# Remaining floor-plan path length to the goal, metres.
float32 distance_remaining

# Collisions counted since the goal was accepted.
uint32 collisions

# Recovery manoeuvres (45-degree turns) since the goal was accepted.
uint32 recoveries

# Distance driven since the goal was accepted, metres.
float32 distance_driven

# The turn of a RECOVERING state: +1 counter-clockwise, -1 clockwise (away from the side that
# touched, the same way again while the robot is wedged; head-on or unknown: counter-clockwise).
# 0 from an older navigator: counter-clockwise.
float32 recovery_direction

# True while a RECOVERING robot backs straight out (wedged: turning alone did not free it),
# before its turn; false while it turns.
bool recovery_backing
