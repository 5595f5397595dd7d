"""soft_arm_control: inner-outer loop task-space controller (ROS-free core) and its ROS 2 nodes."""
