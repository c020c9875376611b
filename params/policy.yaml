# policy_node: the GlocDiff diffusion policy.
policy_node:
  ros__parameters:
    model_path: models/glocdiff.safetensors
    depth_path: models/depth_rgb.safetensors
    num_samples: 8              # K
    selection: clearance        # clearance | first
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
    threads: 2
    jit: true
    seed: 0
    image_timeout: 0.5          # s; older inputs: hold
    pose_timeout: 0.5
    guidance_timeout: 1.0
    require_navigating: true    # predict only while the navigator says NAVIGATING
    sync_timeout: 0.25          # s (wall) to wait for the pose and guidance at an image's stamp
    predict_every_context_frame: false  # true: a step on every context frame, late or not (offline replay)
    image_queue: 100            # frames waiting for the worker; the oldest is dropped beyond
