"""The bag library on its own (soft_arm_bringup.bag): no ROS runtime, no graph. Bags are made
with the library's own writer from messages the typestore serialises."""
import subprocess
import sys

import pytest
from soft_arm_bringup import bag as bag_library
from soft_arm_bringup.bag import BagWriter, diff, recover, typestore


def _clock(ts, sec: int) -> bytes:
    msg = ts.types["rosgraph_msgs/msg/Clock"](clock=ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=0))
    return ts.serialize_cdr(msg, "rosgraph_msgs/msg/Clock")


def _write(path, stamps, changed: int | None = None):
    ts = typestore()
    with BagWriter(path) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for sec in stamps:
            w.write("/clock", sec * 10**9, _clock(ts, sec + (1000 if sec == changed else 0)))
    return path


def test_the_writer_is_a_context_manager_and_its_bag_reads_back(tmp_path):
    from rosbags.rosbag2 import Reader

    path = _write(tmp_path / "a", [0, 1, 2, 3])
    assert (path / "metadata.yaml").exists()
    with Reader(path) as reader:
        assert [c.msgtype for c in reader.connections] == ["rosgraph_msgs/msg/Clock"]
        assert [t for _, t, _ in reader.messages()] == [0, 10**9, 2 * 10**9, 3 * 10**9]
    assert "/clock" in bag_library.info(path)


def test_a_with_block_that_raises_still_closes_a_readable_bag(tmp_path):
    from rosbags.rosbag2 import Reader

    ts = typestore()
    with pytest.raises(RuntimeError, match="stop"), BagWriter(tmp_path / "b") as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.write("/clock", 5, _clock(ts, 0))
        raise RuntimeError("stop")
    with Reader(tmp_path / "b") as reader:
        assert reader.message_count == 1


def test_diff_finds_equal_and_changed_bags(tmp_path):
    a, b, c = (_write(tmp_path / n, [0, 1, 2], changed=ch) for n, ch in (("a", None), ("b", None), ("c", 1)))
    assert diff(a, b)["equal"]
    r = diff(a, c)
    assert not r["equal"] and r["topics"]["/clock"]["differing"] == 1
    assert r["topics"]["/clock"]["first_differing_stamp_ns"] == 10**9


def test_recover_keeps_what_was_flushed_before_a_hard_stop(tmp_path):
    ts = typestore()
    w = BagWriter(tmp_path / "killed")
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for sec in range(10):
        w.write("/clock", sec * 10**9, _clock(ts, sec))
    w.flush()   # the 3 newest stamps stay buffered (writer.flush); then the process "dies"
    assert not (tmp_path / "killed" / "metadata.yaml").exists()
    out, counts = recover(tmp_path / "killed")
    assert counts == {"/clock": 7}


def test_every_public_name_resolves_and_the_library_needs_no_ros_runtime(tmp_path):
    for name in bag_library.__all__:
        assert getattr(bag_library, name) is not None, name
    code = ("import sys\n"
            "from soft_arm_bringup.bag import BagWriter, typestore\n"
            f"p = {str(tmp_path / 'x')!r}\n"
            "ts = typestore()\n"
            "with BagWriter(p) as w:\n"
            "    w.add_topic('/t', 'std_msgs/msg/String')\n"
            "    w.write('/t', 1, ts.serialize_cdr(ts.types['std_msgs/msg/String'](data='x'), 'std_msgs/msg/String'))\n"
            "print('matplotlib' in sys.modules)\n"   # writing does not load the plotting stack
            "from soft_arm_bringup.bag import diff, info\n"
            "assert diff(p, p)['equal'] and '/t' in info(p)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces', 'rcl')))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["False", "[]"], res.stdout   # no ROS runtime at all


def _three_chunk_bag(path, graph_params: bool = False):
    """A closed bag of 3 chunks x 300 String messages (~40 kB a chunk); its chunk indexes.
    graph_params: with paper_damped's graph parameters in its metadata (as launch_graph's bags)."""
    from mcap.reader import make_reader

    ts = typestore()
    with BagWriter(path) as w:
        if graph_params:
            from pathlib import Path

            from soft_arm_bringup.graph import dump, parameters
            from soft_arm_bringup.scenario import load_scenario
            config = Path(__file__).resolve().parents[1] / "config" / "paper_damped.yaml"
            w.set_custom_data("soft_arm.graph_params", dump(parameters(load_scenario(config), 0, True)))
        w.add_topic("/t", "std_msgs/msg/String")
        for chunk in range(3):
            for k in range(300):
                stamp = (chunk * 1000 + k) * 10**6
                w.write("/t", stamp, ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="x" * 100),
                                                      "std_msgs/msg/String"))
            w.flush()
    mcap_file = next(path.glob("*.mcap"))
    with open(mcap_file, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    return mcap_file, chunks


def _messages(mcap_file):
    """(log_time of every message the mcap library reads, with CRC checks)."""
    from mcap.reader import make_reader

    with open(mcap_file, "rb") as f:
        return [m.log_time for _, _, m in make_reader(f, validate_crcs=True).iter_messages()]


@pytest.mark.parametrize("where", ["inside", "header"])
def test_recover_keeps_every_chunk_whose_crc_holds_and_says_what_it_dropped(tmp_path, where):
    """4 KiB zeroed inside chunk 1 of 3 (its CRC fails), or over its record header (the scan must
    find chunk 2 again): recover keeps the messages of the chunks that pass their CRCs, counted
    with the mcap library, and names the damage. It recovered 0 messages before."""
    from soft_arm_bringup.bag.recover import Damage

    mcap_file, chunks = _three_chunk_bag(tmp_path / "bag")
    assert len(chunks) >= 3, chunks
    first = chunks[0]
    in_first = {t for t in _messages(mcap_file) if first.message_start_time <= t <= first.message_end_time}
    raw = bytearray(mcap_file.read_bytes())
    at = first.chunk_start_offset + (first.chunk_length // 2 if where == "inside" else 0)
    raw[at:at + 4096] = bytes(4096)
    mcap_file.write_bytes(bytes(raw))
    damage = Damage()
    out, counts = recover(tmp_path / "bag", tmp_path / "out", damage)
    kept = _messages(next(out.glob("*.mcap")))
    good = 900 - len(in_first)   # (flush holds the 3 newest stamps back: chunk 1 has 297)
    assert len(in_first) > 250 and counts == {"/t": good} and len(kept) == good
    assert not set(kept) & in_first                                     # nothing of the damaged chunk
    assert damage.chunks_dropped == (1 if where == "inside" else 0) and bool(damage), damage
    # a damaged header: from chunk 1 to chunk 2 (its message indexes too) is skipped
    assert damage.bytes_skipped == (0 if where == "inside" else chunks[1].chunk_start_offset - at), damage


def test_recover_of_an_intact_bag_keeps_everything_and_reports_no_damage(tmp_path):
    from soft_arm_bringup.bag.recover import Damage

    mcap_file, _ = _three_chunk_bag(tmp_path / "bag")
    damage = Damage()
    _, counts = recover(tmp_path / "bag", tmp_path / "out", damage)
    assert counts == {"/t": 900} and not damage, damage


@pytest.mark.parametrize("tool", [["soft_arm_bringup.bag.cli", "info"], ["soft_arm_bringup.bag.cli", "analyze"],
                                  ["soft_arm_bringup.replay"], ["soft_arm_bringup.replay", "--regression"]],
                         ids=["info", "analyze", "replay", "replay --regression"])
@pytest.mark.parametrize("damage", ["zeroed", "flipped byte", "cut off"])
def test_every_reading_tool_names_a_damaged_bag_in_one_line_with_exit_2(tmp_path, tool, damage):
    """4 KiB zeroed inside chunk 1 of 3, one byte flipped there, or the file cut off half-way:
    each tool prints one line naming the bag, the damage and `recover` (it raised a traceback,
    exit 1, before)."""
    mcap_file, chunks = _three_chunk_bag(tmp_path / "bag", graph_params="--regression" in tool)
    raw = bytearray(mcap_file.read_bytes())
    at = chunks[0].chunk_start_offset + chunks[0].chunk_length // 2
    if damage == "zeroed":
        raw[at:at + 4096] = bytes(4096)
    elif damage == "flipped byte":
        raw[at] ^= 0xFF
    else:
        raw = raw[:len(raw) // 2]
    mcap_file.write_bytes(bytes(raw))
    args = [sys.executable, "-m", tool[0], *tool[1:2]]
    if tool[0].endswith("cli") and tool[1] == "analyze":
        args += [str(tmp_path / "bag"), "--out", str(tmp_path / "analysis")]
    else:
        args += [str(tmp_path / "bag"), *tool[1:]] if tool[0].endswith("replay") else [str(tmp_path / "bag")]
    res = subprocess.run(args, capture_output=True, text=True, timeout=120)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr[-2000:]
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr[-2000:]
    assert f"{tmp_path / 'bag'}: the bag is damaged (" in lines[0] and "soft_arm_bag recover" in lines[0], lines[0]
