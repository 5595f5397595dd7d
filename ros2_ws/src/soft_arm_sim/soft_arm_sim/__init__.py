"""soft_arm_sim: planar Cosserat-rod simulator (ROS-free core) and its ROS 2 node."""
