"""Typed errors of the bag library. The command line (cli.py) prints them in one line, exit 2."""
from __future__ import annotations


class BagError(Exception):
    """Base of every bag error; the message names the path and what is wrong."""


class BagExistsError(BagError, FileExistsError):
    """The output path exists: rosbag2 bags are written to a new directory."""


class BagNotFoundError(BagError, FileNotFoundError):
    """No bag (or no .mcap file) at the path."""


class BagContentError(BagError):
    """The bag holds no data of the kind asked for (e.g. no /soft_arm/state messages)."""


class NotRecordedByLauncherError(BagError):
    """The bag lacks the graph's parameter file (custom_data soft_arm.graph_params)."""
