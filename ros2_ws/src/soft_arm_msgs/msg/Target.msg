# Task-space target trajectory p*(s, t) and its time derivatives, sampled on the node grid
# (paper eq. (desired trajectory)). Arrays have length N, base (s = 0) to tip (s = l).

std_msgs/Header header   # stamp: sim time t the target is evaluated at (equal to the state's stamp)
uint64 step              # control-step index k the target belongs to

float64[] s              # [m] arc length of each node in the undeformed rod (same grid as RodState.s)
float64[] p_y            # [m] p*, y component
float64[] p_z            # [m] p*, z component
float64[] v_y            # [m/s] p*_t, y component
float64[] v_z            # [m/s] p*_t, z component
float64[] a_y            # [m/s^2] p*_tt, y component
float64[] a_z            # [m/s^2] p*_tt, z component
