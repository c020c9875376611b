# odometry_node: KISS-ICP on /scan -> /odom; source "wheel" passes /wheel/odom through.
odometry_node:
  ros__parameters:
    source: scan
    motion_prior: wheel          # ICP's initial guess: /wheel/odom's increment since the last scan (keeps the yaw
                                 # of a robot that turns suddenly; KISS-ICP's own until /wheel/odom is heard) |
                                 # constant_velocity: KISS-ICP's (the last increment), for a robot without wheels' odometry
    wheel_timeout: 0.5           # s: an older /wheel/odom at a scan is not used as the guess
    odom_frame: odom
    base_frame: base_link
    publish_tf: true             # odom -> base_link on /tf; the sensors below on /tf_static
    camera_frame: camera_link
    camera_xyz: [0.108, 0.0, 0.45]   # m on the base, level, facing forward
    laser_frame: laser
    laser_xyz: [0.0, 0.0, 0.3]
    # KISS-ICP (its own names)
    max_range: 12.0
    min_range: 0.1
    deskew: false
    voxel_size: 0.1              # m; 0.05 under-reads turns on 360-beam scans (max yaw error 0.16 vs 0.03 rad over 8 m)
    max_points_per_voxel: 20
    initial_threshold: 0.5
    min_motion_th: 0.02
    max_num_iterations: 100
    max_jump: 0.5               # m per scan beyond which ICP is reported unhealthy
