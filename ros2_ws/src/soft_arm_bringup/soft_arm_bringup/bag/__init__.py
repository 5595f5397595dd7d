"""rosbag2 (MCAP) bags without rosbag2: writing, recovery, reading and analysis."""
