# The arm's state as an estimator has it (Step 18), for one control step: the estimate on the
# rod's grid in RodState's own fields (a controller reads it as it reads the true state), and how
# sure the estimator is.

soft_arm_msgs/RodState state   # the estimate; state.header.stamp: sim time of the control step it is for
string method                  # the estimator: shape_fit
float64 tip_std                # [m] sqrt of the trace of the tip position's covariance
float64 sample_age             # [s] the stamp less the newest sample's (NaN: no sample yet)
uint32 samples                 # the samples used so far
uint32 skipped                 # the samples that could not be used (no marker visible, or older than the estimate)
