"""Typed errors of the bag library. The command line (cli.py) prints them in one line, exit 2."""
from __future__ import annotations


class BagError(Exception):
    """Base of every bag error; the message names the path and what is wrong."""


class BagExistsError(BagError, FileExistsError):
    """The output path exists: rosbag2 bags are written to a new directory."""


class BagNotFoundError(BagError, FileNotFoundError):
    """No bag (or no .mcap file) at the path."""


def require_bag(path) -> None:
    """BagNotFoundError unless path is a rosbag2 bag (a folder with metadata.yaml)."""
    from pathlib import Path

    path = Path(path)
    if not (path / "metadata.yaml").is_file():
        hint = "no such path" if not path.exists() else "no metadata.yaml"
        raise BagNotFoundError(f"{path}: not a rosbag2 bag ({hint}); if its recorder was killed or its disk "
                               f"filled up, `soft_arm_bag recover {path}` rebuilds one from its .mcap file")


class BagWriteError(BagError, OSError):
    """Writing a bag failed (the disk is full, the folder went away, ...); the message names the
    path and the OS error."""


def write_error(path, e: OSError) -> BagWriteError:
    """A BagWriteError for an OSError raised while writing the bag at path."""
    import errno

    what = "no space left" if e.errno == errno.ENOSPC else (e.strerror or str(e))
    out = BagWriteError(f"{what} on {path}")
    out.errno = e.errno
    return out


class BagDamagedError(BagError):
    """The bag's file is damaged (a chunk fails its CRC, the file is cut off, a record is bad)."""


def open_bag(path):
    """rosbags' Reader on the bag at path, as a context manager; a damaged file, found when it is
    opened or while it is read, raises BagDamagedError: the path, what is wrong, and the command
    that keeps every chunk whose CRC holds."""
    from contextlib import contextmanager

    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError

    @contextmanager
    def reading():
        require_bag(path)
        try:
            with Reader(path) as reader:
                yield reader
        except ReaderError as e:
            raise BagDamagedError(f"{path}: the bag is damaged ({e}); `soft_arm_bag recover {path} --out "
                                  f"<new folder>` keeps every chunk whose CRC holds") from None
    return reading()


class BagContentError(BagError):
    """The bag holds no data of the kind asked for (e.g. no /soft_arm/state messages)."""


class NotRecordedByLauncherError(BagError):
    """The bag lacks the graph's parameter file (custom_data soft_arm.graph_params)."""
