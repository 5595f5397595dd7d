# Actuation applied to the rod: internal moment m_c (paper eq. (m_c)) and internal force n_c
# (paper eq. (actuator model)), in the local (body) frame.
# m_c is sampled at the hinges s_m = 0, ds, ..., l - ds (N - 1 values: where curvature lives on
# the staggered grid, hinge 0 joins the base frame to the first element); the tip carries no
# moment, which is the boundary condition m_c(l) = K_2 theta_s(l). n_c is sampled at the element
# midpoints s_n (N - 1). Jumps of piecewise-constant chamber actuation act between hinges as
# point moments.

uint8 STATUS_OK = 0               # designed m_c realised (ideal actuation, or allocation within bounds)
uint8 STATUS_SATURATED = 1        # at least one chamber at a pressure bound (see message)
# A missing or late actuation is handled by the simulator (sim.timeout_policy), which records it
# as a SimEvent (command_timeout, command_resumed), not by a status here.

std_msgs/Header header   # stamp: equal to the stamp of the RodState this actuation answers
uint64 step              # control-step index of that state

float64[] s_m            # [m] arc length of the hinges (N - 1) where m_c is sampled
float64[] s_n            # [m] arc length of the element midpoints (N - 1) where n_c is sampled (may be empty)
float64[] m_c_design     # [N m] designed internal moment m_c about x, eq. (m_c), before allocation
float64[] m_c            # [N m] realised internal moment applied to the rod (equal to m_c_design if ideal)
float64[] n_c_2          # [N] realised internal force, local b_2 (shear) component (empty: zero)
float64[] n_c_3          # [N] realised internal force, local b_3 (axial) component (empty: zero)

uint32 n_segments        # number of actuated segments (0 for ideal, infinite-dimensional m_c)
uint32 n_chambers        # chambers per segment (alpha)
float64[] pressures      # [Pa] gauge chamber pressures, row-major (n_segments x n_chambers)
uint8[] saturated        # per chamber (row-major): 0 free, 1 at P_min, 2 at P_max
float64 allocation_residual_abs  # [N m^1.5] ||m_c - m_c_design||_L2 over s (absolute)
float64 allocation_residual_rel  # [-] the same relative to ||m_c_design||_L2
float64 compute_time     # [s] wall-clock time of inner loop plus allocation
uint8 status             # one of the STATUS_* constants above
string message           # human-readable detail when status != STATUS_OK
