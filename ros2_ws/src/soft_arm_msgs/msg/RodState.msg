# State of the planar Cosserat rod on its node grid: paper eq. (task representation 2D).
# States are p, theta, V = p_t and w = theta_t (paper Table I, planar reduction p = [p_2 p_3]).
# A controller runs from this message alone (plus its own YAML parameters).
# The grid is staggered (as in PyElastica): positions and linear velocities live on the N nodes,
# rotations and angular velocities on the N - 1 elements between them (at s_theta). Arrays are
# ordered from the clamped base (s = 0) to the free tip (s = l).

std_msgs/Header header   # stamp: sim time t of this state (on /clock); frame_id: base frame of the arm
uint64 step              # control-step index k of this state, t = t0 + k * control_period

float64[] s              # [m] arc length of each node in the undeformed rod, s[0] = 0, s[N-1] = l
float64[] p_y            # [m] centreline position p, y component (global frame), p(0) = 0
float64[] p_z            # [m] centreline position p, z component (global frame); straight rod: p_z = s
float64[] s_theta        # [m] arc length of the element midpoints (N - 1), where theta and omega live
float64[] v_y            # [m/s] linear velocity V = p_t, y component (global frame)
float64[] v_z            # [m/s] linear velocity V = p_t, z component (global frame)
float64[] theta          # [rad] (N - 1) cross-section rotation about x; base frame theta(0) = 0 is implied
float64[] omega          # [rad/s] (N - 1) angular velocity w = theta_t about the x axis

float64 energy           # [J] total mechanical energy (kinetic + elastic + gravitational); NaN if not computed
