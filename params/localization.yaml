# localization_node: map pose = initial pose composed with /odom (or ground truth in sim).
localization_node:
  ros__parameters:
    mode: odom                  # odom | floorplan (odom corrected by the scan against the plan's walls) | ground_truth
    initial_pose: [0.0, 0.0, 0.0]   # map pose of the robot when odometry read zero; or /initialpose
    noise: 0.0                  # a: uniform position noise U(0, a) m (the paper's robustness test)
    seed: 0
    frame_id: map
    odom_frame: odom
    publish_tf: true            # map -> odom on /tf (REP-105)
    # mode floorplan: the scan matched to the floor plan's walls (core/floorplan_localizer.py)
    floorplan.sigma: 0.05                 # m: how close a wall's return lies to the plan's wall
    floorplan.outlier_scale: 0.03         # m: Cauchy scale; returns from furniture, off the walls, count little
    floorplan.max_iterations: 10
    floorplan.max_range: 8.0              # m
    floorplan.max_points: 180             # returns matched per scan
    floorplan.independent_returns: 30     # the scan counts as this many independent returns (covariance)
    floorplan.inlier_distance: 0.15       # m
    floorplan.min_inlier_share: 0.3       # below: a poor match, not used
    floorplan.lost_after: 10              # poor matches in a row: lost (diagnostics ERROR)
    floorplan.lost_sigma: [1.0, 1.0, 0.5]  # m, m, rad: the covariance once lost (the navigator then holds the goal)
    floorplan.odom_noise: [0.05, 0.05, 0.05]          # per metre (x, y) and per radian (yaw) moved
    floorplan.odom_noise_floor: [0.005, 0.005, 0.005]  # m, m, rad per scan
