# Waypoints predicted by the diffusion policy. Published by policy_node, tracked by
# controller_node.

# stamp: stamp of the newest camera image the prediction used (the controller measures
# the plan's age from it and stops when it is stale).
# frame_id: "base_link" at that stamp (origin at the robot, +X forward, +Y left).
std_msgs/Header header

# The chosen waypoint set: m points, metres, agent frame at header.stamp; z = 0.
geometry_msgs/Point[] waypoints

# All K sampled sets, flattened sample-major: point j of sample k is
# samples[k * horizon + j]. Metres, same frame as waypoints; z = 0.
geometry_msgs/Point[] samples

# Number of sampled sets K and points per set m.
uint32 num_samples
uint32 horizon

# Index of the chosen set in samples (0 <= chosen_index < num_samples).
uint32 chosen_index

# Per-sample clearance used to choose: the smallest distance from the sample's
# waypoints to an obstacle seen in the current depth, metres (empty when the
# selection mode does not compute it).
float32[] clearance

# Wall-clock time of the policy step that produced this plan, seconds.
float32 inference_latency

# Age of the newest input image when inference started, seconds.
float32 input_age

# What the plan was made from (a replay remakes it from exactly these, core.replay):
# the stamps of the policy's context frames, oldest first (the first repeated while a new
# context holds fewer frames), of the pose and of the path guidance used (the newest of each
# policy_node had; the guidance was re-expressed from the pose at its own stamp), and the goal.
builtin_interfaces/Time[] context_stamps
builtin_interfaces/Time pose_stamp
builtin_interfaces/Time guidance_stamp
geometry_msgs/Point goal
