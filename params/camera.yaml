# camera_node: frames -> /glocdiff/image at the model's size.
camera_node:
  ros__parameters:
    device: ""                  # V4L2 device ("0" or "/dev/video0"); empty: see video_path / input_topic
    video_path: ""              # a video file instead of a device
    input_topic: /camera/image_raw   # used when neither device nor video_path is set
    fps: 10.0
    width: 96
    height: 96
    loop: false                 # loop a video file
    frame_id: camera_link
    camera_info_topic: ""       # e.g. /camera/camera_info: crop to the model's field of view from the intrinsics ("" = centre crop)
    model_fov_deg: 90.0         # the model's horizontal field of view (MODEL_CARD.md)
    depth_topic: ""             # e.g. /camera/depth/image_raw (aligned with the colour camera) -> /glocdiff/image_depth
    depth_scale: 0.001          # metres per unit of a 16UC1 depth image (millimetres); 32FC1 is metres
