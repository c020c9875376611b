# localization_node: map pose = initial pose composed with /odom (or ground truth in sim).
localization_node:
  ros__parameters:
    mode: odom                  # odom | ground_truth
    initial_pose: [0.0, 0.0, 0.0]   # map pose of the robot when odometry read zero; or /initialpose
    noise: 0.0                  # a: uniform position noise U(0, a) m (the paper's robustness test)
    seed: 0
    frame_id: map
    odom_frame: odom
    publish_tf: true            # map -> odom on /tf (REP-105)
