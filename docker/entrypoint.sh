#!/usr/bin/env bash
# Source ROS 2 and the workspace, keep DDS on loopback unless told otherwise, run the command.
set -e
for f in /opt/ros/jazzy/setup.bash /opt/ros/jazzy/install/setup.bash; do
  [ -f "$f" ] && source "$f" && break
done
source /ws/install/setup.bash
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec "$@"
