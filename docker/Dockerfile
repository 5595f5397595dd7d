# soft_arm on the official ROS 2 Jazzy image (ros2 run / ros2 launch / ros2 bag available).
# CI does not build this image: no Docker engine runs on the CI machine kind. The build steps
# mirror the pip path (scripts/setup.sh): the same workspace, built with colcon.
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-numpy python3-scipy python3-numba python3-matplotlib python3-yaml python3-pip \
      ros-jazzy-rosbag2-storage-mcap ros-jazzy-visualization-msgs \
    && rm -rf /var/lib/apt/lists/*
# Pure-Python bag tools used by the analysis CLI (no ROS runtime needed for them).
RUN pip3 install --break-system-packages rosbags==0.11.9 mcap==1.6.0 mcap-ros2-support==0.6.0

WORKDIR /soft_arm
COPY ros2_ws/src ros2_ws/src
RUN source /opt/ros/jazzy/setup.bash && cd ros2_ws && colcon build --cmake-args -DBUILD_TESTING=OFF

# The graph's parameter file, generated from a scenario exactly as the pip path's launcher does.
ARG SCENARIO=paper_damped
RUN source /opt/ros/jazzy/setup.bash && source ros2_ws/install/setup.bash && mkdir -p /soft_arm/params \
    && python3 -m soft_arm_bringup.graph params ros2_ws/src/soft_arm_bringup/config/${SCENARIO}.yaml --record \
       > /soft_arm/params/graph_params.yaml

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["bash"]
