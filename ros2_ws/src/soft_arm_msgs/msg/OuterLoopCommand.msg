# Outer-loop command: desired rotation theta*(s) and damping gains K_v(s) that solve
# paper eq. (desired rotation differential form) with theta*(0) = 0 and theta*_s(l) = theta_s(l).
# theta* arrays live on the N - 1 elements (s_theta), K_v on the N nodes (s); base to tip.

uint8 STATUS_OK = 0               # solved; relative residual within controller.outer.tolerance
uint8 STATUS_NOT_CONVERGED = 1    # best iterate returned; residual above tolerance (see message)
uint8 STATUS_HELD = 2             # solver failed; the previous theta* and K_v are held (see message)
# A rejected state or target gets no command: the outer-loop node records a SimEvent (invalid_input).

std_msgs/Header header   # stamp: equal to the stamp of the RodState this command answers
uint64 step              # control-step index of that state

float64[] s              # [m] arc length of each node (same grid as RodState.s)
float64[] s_theta        # [m] arc length of the element midpoints (same as RodState.s_theta)
float64[] theta_star     # [rad] desired rotation theta*(s) on the elements (N - 1)
float64[] theta_star_t   # [rad/s] estimate of theta*_t (see soft_arm_control docs for the estimator)
float64[] theta_star_tt  # [rad/s^2] estimate of theta*_tt
float64[] k_v_y          # [1/s] K_v(s) = diag(k_v_y, k_v_z), first diagonal entry (> 0)
float64[] k_v_z          # [1/s] second diagonal entry (> 0)
float64[] n_c_star       # [N] designed axial force n_c (local b_3) on the elements (N - 1), applied with m_c;
                         # empty unless solver is "axial" (the equation solved with n_c as a second unknown)

float64 residual_rel     # [-] design-equation residual ||r||_L2 relative to the sum of the L2 norms of its terms
float64 residual_abs     # [m^1.5/s^2] design-equation residual ||r||_L2 over s (absolute)
uint32 iterations        # solver iterations (or function evaluations for the baseline) this step
float64 solve_time       # [s] wall-clock time of the solve
string solver            # controller.outer.solver: "sweep", "global", "least_squares_baseline" or "axial"
uint8 status             # one of the STATUS_* constants above
string message           # human-readable detail when status != STATUS_OK
