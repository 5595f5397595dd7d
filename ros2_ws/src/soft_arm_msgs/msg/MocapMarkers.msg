# What a motion-capture system gives of the arm (Step 18): K markers at fixed arc lengths on the
# rod, as planar positions, with which of them it saw. Ours rather than geometry_msgs/PoseArray:
# a marker is a point, not a pose; it keeps its identity (its arc length) when it drops out, where a
# PoseArray would have to drop the entry or invent a pose; and the units and the noise are stated.
# Arrays are ordered from the base to the tip (K entries each), as in RodState.

std_msgs/Header header   # stamp: sim time the markers were seen (they arrive `latency` later); frame_id: base
uint64 sample            # the sensor's sample index (its own clock: sample k is due at k / rate)

float64[] s              # [m] arc length of each marker on the undeformed rod
float64[] p_y            # [m] measured position, y component (global frame); NaN where not visible
float64[] p_z            # [m] measured position, z component (global frame); NaN where not visible
bool[] visible           # false: the marker was not seen in this sample (a dropout)
float64 noise            # [m] the measurement's standard deviation per axis, as the sensor states it

float64[] pressures      # [Pa] measured chamber pressures, segments x chambers, row-major; empty if not measured
