"""soft_arm_estimation: the arm's state from what a lab measures (Step 18), ROS-free.

    shape_fit      the Kirchhoff shape fit of motion-capture markers, rates from a Kalman filter on its
                   coefficients (the estimator a user tries first)
    estimator      the scenario's estimation: section, and the estimator it names
    node_sections  the estimator node's parameters
    estimator_node the node: one estimate per control step, in lockstep with the sensor's clock
The markers come from soft_arm_sim.mocap (the sensor model) or a real motion-capture system.
"""
__all__ = ["estimator", "node_sections", "shape_fit"]
