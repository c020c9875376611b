# A blocked move: the commanded motion would have penetrated geometry and was stopped.
# Published by the simulator (or a bumper driver) on /sim/collision.

# stamp: time of the collision; frame_id: "map".
std_msgs/Header header

# Robot pose at the collision, map frame.
geometry_msgs/Pose pose

# Total collisions counted in this episode, including this one.
uint32 count

# Where the blocked move touched, rad in base_link (0 ahead, +left); NaN when the sensor does
# not say (a bumper without sides): consumers read NaN, and an unset 0, as "ahead".
float32 bearing
