# The graph on a real AGV: a V4L2 camera, a 2-D LiDAR on /scan, the base on /cmd_vel.
# Set camera_node.device, planner_node.yaml_filename and localization_node.initial_pose.
nodes:
  - name: camera_node
    executable: camera_node
    params: [camera.yaml]
    parameters: {device: "0"}
    # with a camera driver that publishes its calibration (e.g. v4l2_camera), crop to the
    # model's field of view instead of the centre square:
    # parameters: {input_topic: /image_raw, camera_info_topic: /camera_info}
  - name: odometry_node
    executable: odometry_node
    params: [odometry.yaml]
  - name: localization_node
    executable: localization_node
    params: [localization.yaml]
  - name: planner_node
    executable: planner_node
    params: [planner.yaml]
    parameters: {collision_topic: /bumper/collision}
  - name: policy_node
    executable: policy_node
    params: [policy.yaml]
  - name: controller_node
    executable: controller_node
    params: [controller.yaml]
    parameters: {use_twist_stamped: true}
  - name: navigator_node
    executable: navigator_node
    params: [navigator.yaml]
    parameters: {collision_topic: /bumper/collision}
# glocdiff bringup's lifecycle manager: configured and activated in this order; one that dies or
# stops answering for heartbeat_timeout s takes the others down (cmd_vel zero, the goal ends
# with DEACTIVATED). Add `respawn: true` to a node above to have it restarted and brought back.
lifecycle:
  nodes: [camera_node, odometry_node, localization_node, planner_node, policy_node, controller_node, navigator_node]
  heartbeat_period: 0.5
  heartbeat_timeout: 4.0
