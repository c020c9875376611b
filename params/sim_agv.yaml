# sim_agv_node: the MuJoCo AGV. One of world_dir / map_yaml / world_seed names the world.
sim_agv_node:
  ros__parameters:
    world_dir: ""            # folder from `glocdiff world generate` (world.json, floorplan.yaml, episodes.json)
    map_yaml: ""             # or any Nav2 map YAML ...
    furniture_seed: -1       # ... with seeded furniture (-1: none)
    world_seed: -1           # or a procedural world from this seed
    world_style: apartment   # apartment | office | warehouse | depot (the last two 30-50 m across)
    world_out_dir: ""        # where a map_yaml / world_seed world is written (default /tmp/glocdiff_world_<name>)
    episode: 0               # start pose from this episode of the world
    start: [.nan, .nan, 0.0] # or an explicit start (x, y, yaw), map frame
    real_time_factor: 1.0    # sim seconds per wall second; 0 = as fast as possible
    pace_pose_lag: 0.0       # s; > 0: the clock waits while /localization/pose lags it by more than this
                             # (a test bench on a slow machine; a real robot's clock cannot wait)
    cmd_timeout: 0.3         # s of sim time without /cmd_vel before the robot stops (a base watchdog)
    use_twist_stamped: false
    camera_rate: 10.0        # Hz, sim time
    scan_rate: 10.0
    odom_rate: 50.0
    clock_rate: 50.0
    publish_depth: true
    # SimConfig
    robot_radius: 0.18
    dt: 0.02
    max_linear: 0.5
    max_angular: 1.5
    max_linear_accel: 1.0
    max_angular_accel: 4.0
    camera_width: 96
    camera_height: 96
    camera_fov_deg: 90.0
    camera_height_m: 0.45
    lidar_beams: 360
    lidar_height: 0.3
    lidar_range_max: 12.0
    lidar_range_min: 0.05
    odom_linear_noise: 0.02
    odom_angular_noise: 0.02
    odom_angular_bias: 0.0
    odom_contact_slip: 0.0   # share of the wheels' motion counted while contact holds the base
    seed: 0
    # what the camera sees (sim.looks): plain (flat colours: the benchmark record's look),
    # randomized (textures, lights, shadows, camera faults: training data), held_out (benchmark only)
    look: plain
    look_seed: 0
    look_off: ""             # parts switched off, e.g. "shadows,jpeg" (textures, lights, shadows, exposure,
                             # white_balance, noise, motion_blur, jpeg, extrinsics, lens)
    # /camera/depth/image_raw as a real depth camera gives it (sim.depth_camera): range limits
    # (-inf too near, +inf too far), disparity quantisation, noise growing with range, holes (NaN)
    depth_faults: false
    depth.range_min: 0.2
    depth.range_max: 6.0
    depth.baseline_focal: 2.5
    depth.disparity_step: 0.08
    depth.noise_at_1m: 0.004
    depth.hole_share: 0.03
    depth.edge_jump: 0.25
    depth.edge_hole_prob: 0.5
