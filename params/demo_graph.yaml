# The demo graph (`glocdiff demo`): the simulated AGV and the floor-plan planner as separate
# processes on sim time. The demo sets world_dir and yaml_filename for the world it generates.
use_sim_time: true
nodes:
  - name: sim_agv_node
    executable: sim_agv_node
    params: [sim_agv.yaml]
    parameters: {use_sim_time: false}   # the simulator is the clock
  - name: planner_node
    executable: planner_node
    params: [planner.yaml]
