# The whole graph in simulation, on sim time: the simulated AGV, and every node a robot runs.
# `glocdiff demo` sets world_dir, episode and the floor plan; from the shell:
#   glocdiff bringup params/sim_bringup.yaml --set sim_agv_node.world_dir=out/w \
#     --set planner_node.yaml_filename=out/w/floorplan.yaml --set localization_node.initial_pose=[x,y,yaw]
use_sim_time: true
nodes:
  - name: sim_agv_node
    executable: sim_agv_node
    params: [sim_agv.yaml]
    parameters: {use_sim_time: false}   # the simulator is the clock
  - name: camera_node
    executable: camera_node
    params: [camera.yaml]
  - name: odometry_node
    executable: odometry_node
    params: [odometry.yaml]
  - name: localization_node
    executable: localization_node
    params: [localization.yaml]
  - name: planner_node
    executable: planner_node
    params: [planner.yaml]
  - name: policy_node
    executable: policy_node
    params: [policy.yaml]
  - name: controller_node
    executable: controller_node
    params: [controller.yaml]
  - name: navigator_node
    executable: navigator_node
    params: [navigator.yaml]
# glocdiff bringup's lifecycle manager: these nodes start unconfigured and are configured and
# activated in this order; one that dies or stops answering takes the others down (the
# controller publishes zero, a running goal ends with DEACTIVATED). The simulator is not
# managed: it is the robot, and its /clock must keep running.
lifecycle:
  nodes: [camera_node, odometry_node, localization_node, planner_node, policy_node, controller_node, navigator_node]
  heartbeat_period: 0.5
  heartbeat_timeout: 4.0
