"""rosbag2 (MCAP) bags without rosbag2, as a library: writer.py (the recorder's writer), recover.py
(after a hard kill), read.py (into numpy), analyze.py (metrics, figures), errors.py (typed
errors), cli.py (the soft_arm_bag command). See docs/bags.md."""
