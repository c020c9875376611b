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

# Stamps of the pose and the path guidance the plan was made from (provenance for replays).
# pose_stamp equals header.stamp unless the pose at the image's stamp had not arrived within
# policy_node's sync_timeout (then it is the newest pose's); guidance_stamp is the newest
# guidance at or before header.stamp that had arrived. A plan whose three stamps are equal
# used exactly the inputs a replay of the same messages gives it.
builtin_interfaces/Time pose_stamp
builtin_interfaces/Time guidance_stamp
