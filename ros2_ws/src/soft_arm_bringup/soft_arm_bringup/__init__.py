"""soft_arm_bringup: scenarios, launcher, bag recording and analysis of the soft_arm graph."""
