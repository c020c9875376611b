# policy_node: the GlocDiff diffusion policy.
policy_node:
  ros__parameters:
    model_path: models/glocdiff.safetensors
    depth_path: models/depth_rgb.safetensors   # the RGB-D model: models/glocdiff_rgbd + depth_autoencoder,
                                               # planning on /glocdiff/image_depth (camera_node.depth_topic)
    num_samples: 8              # K
    selection: guidance         # guidance: of the safe samples, the one nearest the guidance | clearance: the first safe one | first
    safety_margin: 0.05         # m beyond robot_radius a chosen sample keeps from seen obstacles
    obstacle_min_height: 0.2    # m; lower depth points count as floor
    obstacle_max_range: 2.5     # m
    diffusion_steps: 0          # 0: the model's 10 DDPM steps; n < 10: strided DDIM
    ddim: false
    image_size: 96
    frame_spacing: 0.2          # s between context frames (MODEL_CARD.md)
    camera_fov_deg: 90.0
    camera_height_m: 0.45
    camera_forward_m: 0.108
    robot_radius: 0.18
    obstacle_memory: 0          # context frames whose seen obstacles clearance also avoids (0: the current depth)
    map_clearance: true         # the choice also keeps off the walls and marks near the robot (/glocdiff/obstacles:
                                # planner_node obstacle_radius > 0), not only what the current depth shows
    map_margin: 0.05            # m beyond robot_radius a chosen sample keeps from those (0: the planner's inflation)
    clearance_cell: 0.01        # m; clearance is exact to a cell of this size
    threads: 2
    jit: true
    seed: 0
    backend: auto               # torch | onnxruntime (the files of `glocdiff export onnx` in onnx_dir) | auto: onnxruntime where onnx_dir holds an export of these weights, else torch
    onnx_dir: models/onnx
    onnx_providers: CPUExecutionProvider   # comma-separated, preferred first (CUDAExecutionProvider, TensorrtExecutionProvider)
    image_timeout: 1.0          # s; an older frame is not predicted on
    pose_timeout: 0.5           # s between the image's stamp and the newest pose
    guidance_timeout: 1.0
    require_navigating: true    # predict only while the navigator says NAVIGATING
    image_queue: 100            # frames waiting for the worker; the oldest is dropped beyond
    replay_plans_topic: ""      # recorded plans to remake from their inputs (a bag's /glocdiff/waypoints remapped); "" = live
    map_frame: map              # the floor plan's, the pose's and the goal's frame; messages in another are refused
    slowdown: 1.0               # each step takes this many times as long, on purpose (load tests); 1: as fast as it is
    publish_depth: true         # each step's depth on /glocdiff/depth (32FC1), for planner_node's seen_marks
