# navigator_node: the NavigateToGoal action server.
navigator_node:
  ros__parameters:
    goal_tolerance: 0.25        # tau_d, m
    timeout: 180.0              # s
    recovery_angle: 0.785398    # 45 degrees
    recovery_timeout: 3.0
    recovery_stuck_distance: 0.1   # m; a collision this close to the last turn's start turns the same way again
    recovery_backup_distance: 0.0  # m backed straight out before that turn (wedged); 0: never (Nav2's BackUp: 0.3)
    pose_timeout: 2.0           # s without a pose during a goal: the goal ends
    first_pose_timeout: 10.0    # s a new goal waits for a first pose, a running clock and a live policy_node (bringup, respawn)
    planner_timeout: 5.0        # s a new goal waits for planner_node's answer to /planner/set_goal (PIPELINE_NOT_READY after)
    feedback_rate: 2.0
    status_period: 0.05         # s between status heartbeats and between the goal's checks
    frame_id: map
    collision_topic: /sim/collision
    policy_lease: 0.3           # s: policy_node must show it is alive this often during a goal (0: not watched)
    policy_lost_timeout: 1.0    # s lost before the goal ends with PIPELINE_NOT_READY (the controller stops at once)
    plan_timeout: 15.0          # s navigating with no new plan before the goal ends with PIPELINE_NOT_READY (0: off)
    max_pose_sigma: 0.5         # m; a pose less certain than this is lost: the robot stops, the goal is held (0: off)
    lost_hold_timeout: 30.0     # s held in a row before the goal ends with LOCALIZATION_LOST
