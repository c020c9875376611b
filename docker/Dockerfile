# GlocDiff-ROS on x86_64 with ROS 2 Jazzy from apt: the workspace built as a ROS user would
# (rosdep for what ROS packages, pip for what rosdep does not know, colcon build).
#   docker build -f docker/Dockerfile -t glocdiff-ros .
#   docker run --rm -it glocdiff-ros                      # the demo graph, ros2 launch
#   docker run --rm -it glocdiff-ros ros2 run glocdiff_ros planner_node --ros-args -p yaml_filename:=...
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    MUJOCO_GL=egl \
    GLOCDIFF_ROOT=/ws

# EGL (Mesa) for MuJoCo's off-screen camera, pip for the wheels rosdep does not know.
RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-pip libegl1 libegl-mesa0 libgl1 libgles2 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY requirements.txt ./
COPY src/ src/
COPY params/ params/
COPY models/ models/
COPY docker/entrypoint.sh /entrypoint.sh

# ROS dependencies from package.xml (rclpy, common interfaces, numpy, opencv, yaml, ...).
RUN apt-get update && rosdep update --rosdistro jazzy \
    && rosdep install --from-paths src --ignore-src --rosdistro jazzy -y \
    && rm -rf /var/lib/apt/lists/*

# The rest at the versions pinned in requirements.txt; torch is the CPU build, no torchvision.
RUN pip3 install --break-system-packages --no-cache-dir --index-url https://download.pytorch.org/whl/cpu \
      "$(grep -E '^torch==' requirements.txt)" \
    && pip3 install --break-system-packages --no-cache-dir \
      $(grep -E '^(mujoco|kiss-icp|mcap|mcap-ros2-support|tcod|safetensors|tqdm|rosbags|onnxruntime|onnx|onnxscript|onnx-ir|ml_dtypes|protobuf|flatbuffers)==' requirements.txt)

RUN source /opt/ros/jazzy/setup.bash && colcon build --symlink-install --cmake-args -DBUILD_TESTING=OFF \
    && ln -s /ws/install/glocdiff_ros/lib/glocdiff_ros/glocdiff /usr/local/bin/glocdiff
# the shipped models as ONNX files (RGB in models/onnx, RGB-D in models/onnx/rgbd), which
# policy_node runs with ONNX Runtime (backend auto)
RUN source /opt/ros/jazzy/setup.bash && source install/setup.bash && glocdiff export onnx --out models/onnx \
    && glocdiff export onnx --model models/glocdiff_rgbd.safetensors --depth models/depth_autoencoder.safetensors --out models/onnx/rgbd

ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "glocdiff_ros", "glocdiff.launch.py"]
