# controller_node: PD waypoint tracking -> /cmd_vel.
controller_node:
  ros__parameters:
    controller_frequency: 20.0
    waypoint_timeout: 1.5       # s; older waypoints: publish zero and warn (above the policy step in a busy graph)
    odom_timeout: 0.5
    use_twist_stamped: false
    require_navigating: true
    recovery_angular_speed: 1.0 # rad/s while the navigator recovers from a collision
    recovery_backup_speed: 0.15 # m/s backwards while the navigator's recovery backs out
    odom_topic: /odom
    policy_lease: 0.3           # s: policy_node must show it is alive this often, else zero at once; 0: plans from a bag
                                # (a bag's status too: navigator_lease 0; leases under 0.2 s match no publisher)
    localization_lease: 0.3     # s: the same for localization_node's /localization/pose (0: not watched)
    localization_timeout: 1.0   # s without a /localization/pose once one was heard: zero (0: not watched)
    navigator_lease: 0.3        # s: the same for navigator_node's /glocdiff/status (0: not watched)
    lookahead: 0.35
    kp_linear: 1.6
    kp_angular: 2.5
    kd_angular: 0.15
    max_linear: 0.5
    max_angular: 1.5
    max_linear_accel: 1.0
    max_angular_accel: 4.0
    rotate_in_place_angle: 1.0
    goal_tolerance: 0.1
