"""The main job (README Quick start, command 1).

Until the simulator and controller nodes land this is a smoke run of the graph's transport
(see soft_arm_bringup.smoke); the README says so.
"""
import sys

from soft_arm_bringup import smoke

if __name__ == "__main__":
    sys.exit(smoke.main([]))
