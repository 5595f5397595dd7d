"""rosbag2 (MCAP) bags without rosbag2, as a library (no ROS runtime; see docs/bags.md):

    writer.py     BagWriter: the recorder's writer (a context manager), as Jazzy writes bags
    read.py       read_bag: a bag into numpy (BagData), the graph's grid and parameters
    analyze.py    metrics, figures, info, compare, diff
    recover.py    recover: a bag after a hard kill (whatever was flushed)
    typestore.py  the message definitions (our .msg files, or the ones a bag carries)
    errors.py     typed errors (BagError and its kinds)
    cli.py        the soft_arm_bag command

The reading and analysis names are imported on first use, so that the recorder, which needs the
writer only, does not load numpy's analysis or matplotlib. (`analyze` is the module; its function
is `soft_arm_bringup.bag.analyze.analyze`.)
"""
from __future__ import annotations

import importlib

from .errors import (
    BagContentError,
    BagError,
    BagExistsError,
    BagNotFoundError,
    BagWriteError,
    NotRecordedByLauncherError,
)
from .recover import recover
from .typestore import typestore, typestore_of
from .writer import BagWriter

_LAZY = {"read_bag": "read", "BagData": "read", "graph_params_of": "read", "compare": "analyze", "diff": "analyze",
         "info": "analyze", "metrics": "analyze"}
__all__ = ["BagContentError", "BagData", "BagError", "BagExistsError", "BagNotFoundError", "BagWriteError",
           "BagWriter", "NotRecordedByLauncherError", "compare", "diff", "graph_params_of", "info", "metrics",
           "read_bag", "recover", "typestore", "typestore_of"]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
