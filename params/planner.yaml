# planner_node: A* on the floor plan -> /plan and /glocdiff/path_guidance.
planner_node:
  ros__parameters:
    yaml_filename: ""        # the floor plan, Nav2 map_server format
    frame_id: map
    robot_frame: base_link
    publish_rate: 10.0       # Hz (/plan; and guidance when guidance_on_pose is false)
    guidance_on_pose: false  # true: guidance for every /localization/pose; false: at publish_rate, stamped with the pose planned from
    pose_timeout: 1.0        # s; an older /localization/pose is not planned from
    contact_marks: true      # collisions are marked on the plan (cleared per goal), guidance goes around them
    contact_depth: 0.5       # m beyond the touched arc that a collision marks (furniture has depth)
    collision_topic: /sim/collision
    seen_marks: true         # what depth_topic shows ahead is marked on the plan too, cleared when seen free
    depth_topic: /glocdiff/depth   # policy_node's predicted depth (or a depth camera's: 32FC1, metres)
    obstacle_radius: 2.0     # m; > 0: the walls and marks this near the pose on /glocdiff/obstacles with each
                             # guidance (OccupancyGrid), for policy_node's map_clearance (0: not published)
    obstacles_seen: true     # that window holds the seen marks too (false: the walls and bumps only)
    # SeenObstacleConfig (with seen_marks)
    seen.min_hits: 2         # frames that show a cell occupied before it is marked
    seen.clear_after: 1      # frames that show a marked cell free before it is cleared
    seen.max_range: 2.0      # m
    seen.columns: 24         # image columns cast as rays
    seen.min_height: 0.2     # m; lower points are floor
    seen.max_height: 1.6     # m
    seen.camera_fov_deg: 90.0   # the camera the depth comes from (policy.yaml's camera_*)
    seen.camera_height: 0.45
    seen.camera_forward: 0.108
    # PlannerConfig
    robot_radius: 0.18
    wall_cost: 0.5
    wall_cost_distance: 0.1
    snap_distance: 0.5
    lethal_threshold: 65
    unknown_is_obstacle: true
    cache_goals: 4
    window_replan_cells: 250000   # after a new mark, larger maps re-plan in a window around the robot
    replan_window: 3.0       # m, that window's half width (it doubles, then the whole map, when it cannot show the path)
    detour_factor: 0.0       # a marked route this many times the floor plan's (and detour_min longer) drops the seen
                             # marks, then the bumps' depth: marks on both sides of a narrow gap can close it (0: never)
    detour_min: 10.0         # m
    mark_inflation: 0.0      # m; cells this near a mark (bump or seen) are marked too: a gap beside furniture must be
                             # this much wider than the robot to be planned through (the floor plan's doors keep their width)
    # GuidanceConfig
    guidance.horizon: 32
    guidance.spacing: 0.045
    guidance.smooth_window: 5
