"""soft_arm_common: what more than one soft_arm package uses.

ROS-free (numpy only): errors, schema, convert. With rclpy: names, qos, markers, node, spin.
"""
