#!/bin/bash
set -e
source /opt/ros/jazzy/setup.bash
source /soft_arm/ros2_ws/install/setup.bash
exec "$@"
