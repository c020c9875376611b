# Path guidance C_g (paper, "Directional Cue Module"): the first m points of the
# floor-plan A* path from the current pose towards the goal, expressed in the agent
# frame and resampled at a fixed spacing. Published by planner_node, read by policy_node.

# stamp: time of the pose the guidance was computed from.
# frame_id: the agent frame, "base_link" (origin at the robot, +X forward, +Y left).
std_msgs/Header header

# m points along the path, metres, agent frame; z is always 0. When the path is
# shorter than m points, the last point (the goal) is repeated.
geometry_msgs/Point[] points

# Distance between consecutive points along the path, metres (0.045 by default).
float32 spacing

# Length of the whole remaining floor-plan path to the goal, metres.
float32 path_length

# Goal position in the agent frame, metres.
geometry_msgs/Point goal
