"""Bags: a real rosbag2 (v9, MCAP) layout, complete schemas and QoS, readable by rosbags and by the
mcap library's ROS 2 decoder without our workspace, and recoverable after SIGKILL of the recorder."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]


def _publisher_script(tmp_path, n, rate):
    script = tmp_path / "pub.py"
    script.write_text(f"""
import time, numpy as np, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from soft_arm_msgs.msg import RodState
from rosgraph_msgs.msg import Clock
rclpy.init()
node = rclpy.create_node("bag_test_pub")
q = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(RodState, "/soft_arm/state", q)
clk = node.create_publisher(Clock, "/clock", q)
while pub.get_subscription_count() < 1 or clk.get_subscription_count() < 1:
    rclpy.spin_once(node, timeout_sec=0.05)
time.sleep(0.5)
for k in range({n}):
    m = RodState(step=k, s=np.linspace(0, 0.5, 11), p_y=np.full(11, float(k)), p_z=np.zeros(11), v_y=np.zeros(11),
                 v_z=np.zeros(11), theta=np.zeros(10), omega=np.zeros(10))
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 5_000_000, 10**9)
    c = Clock(); c.clock = m.header.stamp
    pub.publish(m); clk.publish(c)
    print(k, flush=True)
    time.sleep({1.0 / rate})
time.sleep(1.0)
""")
    return script


RECORDER = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/recorder_node"


def _recorder(bag, flush=0.2, take=0.05):
    """The recorder alone; the test's publisher is outside any graph, so its messages are recorded
    on their topics (graph_sources false; tests/test_strangers.py has the graph's case)."""
    return subprocess.Popen([str(RECORDER), "--ros-args", "-p", f"output:={bag}", "-p", f"flush_period:={flush}",
                             "-p", f"take_period:={take}", "-p", "graph_sources:=false"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.parametrize("take", [0.05, 0.0], ids=["taken every 50 ms", "callback per message"])
def test_bag_is_complete_and_readable_without_the_workspace(tmp_path, take):
    bag = tmp_path / "bag"
    rec = _recorder(bag, take=take)
    pub = subprocess.run([sys.executable, str(_publisher_script(tmp_path, 200, 200))], capture_output=True,
                         timeout=120)
    assert pub.returncode == 0, pub.stderr[-2000:]
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=30) == 0
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {"/soft_arm/state": 200, "/clock": 200}
    for t in meta["topics_with_message_count"]:
        md = t["topic_metadata"]
        assert md["serialization_format"] == "cdr" and isinstance(md["offered_qos_profiles"], list)
        assert md["offered_qos_profiles"][0]["reliability"] == "reliable"  # as offered (v9 spells it out)
    # The mcap library and its ROS 2 decoder, in a process without the workspace on its paths.
    code = f"""
import sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
with open(r"{bag / 'bag.mcap'}", "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    n = 0
    for schema, channel, message, decoded in reader.iter_decoded_messages(topics=["/soft_arm/state"]):
        if n == 3:
            print(schema.encoding, schema.name, decoded.step, list(decoded.p_y)[:2], decoded.header.stamp.nanosec)
        n += 1
    print("count", n)
"""
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH")}
    env["PYTHONPATH"] = ""  # no workspace: only the venv's site-packages (mcap, mcap_ros2)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    print("\n" + out.stdout)
    assert out.returncode == 0, out.stderr
    assert "ros2msg soft_arm_msgs/msg/RodState 3 [3.0, 3.0] 15000000" in out.stdout
    assert "count 200" in out.stdout
    from soft_arm_bringup.bag.read import read_bag
    d = read_bag(bag)
    assert d.p.shape == (200, 11, 2) and d.p[7, 0, 0] == 7.0


def test_foreign_stamps_neither_kill_the_recorder_nor_lose_a_message(tmp_path):
    """A stranger on the domain publishes events stamped -1 s and 1e9 s among the run's states:
    every message is recorded (the out-of-range ones at the newest sim time) and the bag stays
    readable by our tools."""
    bag = tmp_path / "bag"
    rec = _recorder(bag, take=0.0)
    script = tmp_path / "stranger.py"
    script.write_text('''
import time, numpy as np, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from soft_arm_msgs.msg import RodState, SimEvent
rclpy.init()
node = rclpy.create_node("stranger")
q = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
state = node.create_publisher(RodState, "/soft_arm/state", q)
events = node.create_publisher(SimEvent, "/soft_arm/events", q)
while state.get_subscription_count() < 1 or events.get_subscription_count() < 1:
    rclpy.spin_once(node, timeout_sec=0.05)
time.sleep(0.5)
s = np.linspace(0, 0.5, 11)
for k in range(40):
    m = RodState(step=k, s=s, p_y=np.zeros(11), p_z=s.copy(), v_y=np.zeros(11), v_z=np.zeros(11),
                 theta=np.zeros(10), omega=np.zeros(10))
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 5_000_000, 10**9)
    state.publish(m)
    if k in (10, 20):
        ev = SimEvent(level=1, source="stranger", code="x", text="negative" if k == 10 else "far future")
        ev.header.stamp.sec = -1 if k == 10 else 1_000_000_000
        events.publish(ev)
    time.sleep(0.01)
time.sleep(1.0)
''')
    pub = subprocess.run([sys.executable, str(script)], capture_output=True, timeout=120)
    assert pub.returncode == 0, pub.stderr[-2000:]
    assert rec.poll() is None  # still alive
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=30) == 0
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {"/soft_arm/state": 40, "/soft_arm/events": 2}
    assert meta["duration"]["nanoseconds"] <= 40 * 5_000_000  # not 31 years
    from soft_arm_bringup.bag.read import read_bag
    d = read_bag(bag)
    assert len(d.t) == 40 and [e[4] for e in d.events] == ["negative", "far future"]
    info = subprocess.run([sys.executable, "-m", "soft_arm_bringup.bag.cli", "info", str(bag)], capture_output=True,
                          text=True, timeout=60)
    assert info.returncode == 0 and "40 states" in info.stdout, info.stdout + info.stderr


@pytest.mark.parametrize("field, value", [("take_period", "-0.1"), ("flush_period", "0.0"),
                                          ("discovery_period", "'often'")])
def test_recorder_rejects_a_bad_period_by_name(tmp_path, field, value):
    out = subprocess.run([str(RECORDER), "--ros-args", "-p", f"output:={tmp_path / 'bag'}", "-p", f"{field}:={value}"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stderr[-2000:]
    assert f"invalid parameters: {field} = " in out.stderr and "must be" in out.stderr, out.stderr[-2000:]


def test_recorder_sigkill_is_recoverable_up_to_the_last_flush(tmp_path):
    from soft_arm_bringup.bag.read import read_bag
    from soft_arm_bringup.bag.recover import recover

    bag = tmp_path / "bag"
    rec = _recorder(bag, flush=0.2)
    pub = subprocess.Popen([sys.executable, str(_publisher_script(tmp_path, 2000, 100))], stdout=subprocess.PIPE,
                           text=True)
    sent = -1
    t0 = time.monotonic()
    while sent < 300 and time.monotonic() - t0 < 60:
        sent = int(pub.stdout.readline())
    time.sleep(0.1)
    rec.send_signal(signal.SIGKILL)
    rec.wait(timeout=10)
    killed_at = sent
    pub.kill()
    pub.wait()
    assert not (bag / "metadata.yaml").exists()  # a hard kill leaves no metadata
    out, counts = recover(bag)
    d = read_bag(out)
    n = counts["/soft_arm/state"]
    print(f"\nSIGKILL after ~{killed_at} states sent; recovered {n} states and {counts['/clock']} clock messages")
    # Everything up to the last flush (0.2 s = ~20 messages at 100 Hz before the kill) is back, in order.
    assert n >= killed_at - 60
    assert list(d.p[:, 0, 0]) == [float(k) for k in range(n)]


def test_fuzz_the_recorder_with_random_stamps_sizes_and_types(tmp_path):
    """A fuzzed recorder: 1400 random messages of all seven of the graph's types on their topics: random
    stamps (negative, far future, any nanosecond), random array sizes and values (NaN, inf). The
    recorder survives, the bag holds every message, `soft_arm_bag info` reads it, and the mcap
    library decodes every message of it with its CRCs checked."""
    bag = tmp_path / "bag"
    rec = _recorder(bag, flush=0.2, take=0.0)
    script = tmp_path / "fuzz.py"
    script.write_text('''
import time, numpy as np, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from soft_arm_msgs.msg import Actuation, OuterLoopCommand, RodState, SimEvent, Target
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker, MarkerArray
rclpy.init()
node = rclpy.create_node("fuzzer")
q = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
types = {"/soft_arm/state": RodState, "/soft_arm/target": Target, "/soft_arm/outer_command": OuterLoopCommand,
         "/soft_arm/actuation": Actuation, "/soft_arm/events": SimEvent, "/clock": Clock,
         "/soft_arm/markers": MarkerArray}
pubs = {t: node.create_publisher(c, t, q) for t, c in types.items()}
while any(p.get_subscription_count() < 1 for p in pubs.values()):
    rclpy.spin_once(node, timeout_sec=0.05)
time.sleep(0.5)
rng = np.random.default_rng(7)
special = [np.nan, np.inf, -np.inf, 0.0, 1e300, -1e-300]

def stamp(st):
    st.sec = int(rng.choice([-1, -2**31, 0, 1, 2**31 - 1, int(rng.integers(-100, 100))]))
    st.nanosec = int(rng.integers(0, 10**9))

def fill(m):
    for field, ftype in m.get_fields_and_field_types().items():
        if ftype == "sequence<double>":
            n = int(rng.choice([0, 1, 3, 11, 500]))
            a = rng.normal(0, 10 ** rng.uniform(-3, 6), n)
            if n and rng.random() < 0.3:
                a[rng.integers(n)] = rng.choice(special)
            setattr(m, field, a)
        elif ftype == "double":
            setattr(m, field, float(rng.choice(special + [1.0])))
        elif ftype in ("uint64", "int64"):
            setattr(m, field, int(rng.integers(0, 2**62)))
        elif ftype == "uint32":
            setattr(m, field, int(rng.integers(0, 2**32)))
        elif ftype in ("uint8", "int8", "byte"):
            setattr(m, field, int(rng.integers(0, 128)))
        elif ftype == "string":
            setattr(m, field, "".join(chr(int(c)) for c in rng.integers(32, 0x2FF, int(rng.integers(0, 40)))))
        elif ftype == "sequence<uint8>":
            setattr(m, field, bytes(rng.integers(0, 256, int(rng.integers(0, 50))).astype(np.uint8)))
    return m

sent = 0
for k in range(200):
    for topic, cls in types.items():
        if cls is Clock:
            m = Clock(); stamp(m.clock)
        elif cls is MarkerArray:
            m = MarkerArray(markers=[Marker(id=int(rng.integers(0, 100))) for _ in range(int(rng.integers(0, 4)))])
            for mk in m.markers:
                stamp(mk.header.stamp)
        else:
            m = fill(cls()); stamp(m.header.stamp)
        pubs[topic].publish(m)
        sent += 1
    time.sleep(0.005)
time.sleep(1.5)
print("sent", sent, flush=True)
''')
    pub = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=180)
    assert pub.returncode == 0, pub.stderr[-3000:]
    assert "sent 1400" in pub.stdout
    assert rec.poll() is None  # the recorder survived all of it
    rec.send_signal(signal.SIGINT)
    assert rec.wait(timeout=30) == 0
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {t: 200 for t in ("/soft_arm/state", "/soft_arm/target", "/soft_arm/outer_command",
                                       "/soft_arm/actuation", "/soft_arm/events", "/clock", "/soft_arm/markers")}
    info = subprocess.run([sys.executable, "-m", "soft_arm_bringup.bag.cli", "info", str(bag)], capture_output=True,
                          text=True, timeout=60)
    assert info.returncode == 0 and "Traceback" not in info.stderr, info.stderr
    print("\n" + info.stdout)
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(bag / "bag.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        decoded = sum(1 for _ in reader.iter_decoded_messages())
    assert decoded == 1400


def test_bags_are_written_as_jazzy_writes_them(graph_run, ros_context):
    """Bags as Jazzy writes them: chunk, data and summary CRCs computed and verified by the mcap reader,
    ros_distro jazzy, the RIHS01 type hash in metadata.yaml and in the channel metadata (the hash
    rclpy itself reports for the type), and the CDR padding after the last field declared."""
    import rclpy
    from mcap.reader import make_reader
    from mcap.records import Chunk, Footer
    from mcap.stream_reader import StreamReader
    from soft_arm_bringup.bag.typestore import typestore
    from soft_arm_msgs.msg import RodState

    out, res = graph_run
    bag = out / "bag"
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["ros_distro"] == "jazzy"
    hashes = {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
              for t in meta["topics_with_message_count"]}
    with open(bag / "bag.mcap", "rb") as f:
        records = list(StreamReader(f, emit_chunks=True, validate_crcs=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    footer = next(r for r in records if isinstance(r, Footer))
    assert chunks and all(c.uncompressed_crc != 0 for c in chunks) and footer.summary_crc != 0
    ts = typestore()
    padded = declared = 0
    with open(bag / "bag.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for ch in reader.get_summary().channels.values():
            assert ch.metadata["topic_type_hash"] == hashes[ch.topic] and hashes[ch.topic].startswith("RIHS01_")
        for schema, _channel, message in reader.iter_messages():
            exact = len(ts.serialize_cdr(ts.deserialize_cdr(message.data, schema.name), schema.name))
            pad = len(message.data) - exact
            padded += pad > 0
            declared += pad == (message.data[3] & 3)
        n = sum(1 for _ in reader.iter_messages())
    assert declared == n and padded > 0, (declared, padded, n)   # some do pad, and every one says so
    node = rclpy.create_node("hash_probe", context=ros_context)
    try:
        node.create_publisher(RodState, "/hash_probe/state", 1)
        rclpy_hash = str(node.get_publishers_info_by_topic("/hash_probe/state")[0].topic_type_hash)
    finally:
        node.destroy_node()
    assert rclpy_hash == hashes["/soft_arm/state"], (rclpy_hash, hashes["/soft_arm/state"])


def test_the_same_scenario_gives_the_same_bag(graph_run, tmp_path):
    """Deterministic by default: the main job run again writes the same messages (soft_arm_bag
    diff: every field but the wall-clock compute times; markers of one stamp from two publishers
    compared in content order), and the same events apart from start-up retries, whose number
    depends on discovery."""
    import json
    import subprocess

    from soft_arm_bringup.bag.analyze import diff

    first, res = graph_run
    assert res.returncode == 0, res.stderr[-3000:]
    again = tmp_path / "again"
    exe = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"
    res = subprocess.run([str(exe), "paper_damped", "--duration", "1.0", "--out", str(again)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    r = diff(first / "bag", again / "bag")
    assert set(r["topics"]) >= {"/soft_arm/state", "/soft_arm/actuation", "/soft_arm/markers"}
    for topic, t in r["topics"].items():
        if topic != "/soft_arm/events":
            assert t["a"] == t["b"] > 0 and t["differing"] == 0, (topic, t)
    assert r["equal"], r["topics"]["/soft_arm/events"]   # start-up retries are counted apart
    assert r["metadata_differs"]["types"] == [] and r["metadata_differs"]["schemas"] == []
    codes = [[e["code"] for e in json.loads((run / "metrics.json").read_text())["events"] if e["code"] != "start_retry"]
             for run in (first, again)]
    assert codes[0] == codes[1]


def test_diff_counts_bit_for_bit_repeats_apart_and_names_a_changed_message(tmp_path):
    """soft_arm_bag diff: a message repeated bit for bit at its stamp (state 0 offered again at
    start-up) is counted apart, not as a difference; a changed field is a difference."""
    from soft_arm_bringup.bag.analyze import diff
    from soft_arm_bringup.bag.typestore import typestore
    from soft_arm_bringup.bag.writer import BagWriter

    ts = typestore()
    Clock = ts.types["rosgraph_msgs/msg/Clock"]
    Time = ts.types["builtin_interfaces/msg/Time"]

    def bag(name, stamps):
        w = BagWriter(tmp_path / name)
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for sec in stamps:
            w.write("/clock", int(sec * 1e9), ts.serialize_cdr(Clock(clock=Time(sec=sec, nanosec=0)),
                                                               "rosgraph_msgs/msg/Clock"))
        w.close()
        return tmp_path / name

    a, b, c = bag("a", [0, 0, 0, 1, 2]), bag("b", [0, 1, 2]), bag("c", [0, 1, 3])
    r = diff(a, b)
    assert r["equal"] and r["topics"]["/clock"] == {"a": 3, "b": 3, "differing": 0, "first_differing_stamp_ns": None,
                                                    "repeats_a": 2, "repeats_b": 0, "wall_clock_events": [0, 0]}
    r = diff(b, c)
    assert not r["equal"] and r["topics"]["/clock"]["differing"] == 1


def test_a_bag_written_with_an_older_message_definition_is_read_with_it(tmp_path):
    """A bag recorded before a field was added (OuterLoopCommand without n_c_star) is decoded
    with the definition it carries, not the current .msg (which cannot decode it); recover and
    diff keep that definition."""
    from rosbags.rosbag2 import Reader
    from rosbags.serde import SerdeError
    from soft_arm_bringup.bag.analyze import diff
    from soft_arm_bringup.bag.recover import recover
    from soft_arm_bringup.bag.typestore import msg_dir, store_with, typestore, typestore_of
    from soft_arm_bringup.bag.writer import BagWriter

    msgtype = "soft_arm_msgs/msg/OuterLoopCommand"
    current = (msg_dir() / "OuterLoopCommand.msg").read_text()
    old_text = "\n".join(line for line in current.splitlines()
                         if not line.startswith("float64[] n_c_star") and "empty unless solver" not in line)
    assert old_text != current
    old = store_with({msgtype: old_text})
    Header, Time = old.types["std_msgs/msg/Header"], old.types["builtin_interfaces/msg/Time"]
    theta_star = np.array([0.1, -0.2, 0.3, 0.05])
    msg = old.types[msgtype](
        header=Header(stamp=Time(sec=0, nanosec=5_000_000), frame_id=""), step=1, s=np.linspace(0, 1, 5),
        s_theta=np.linspace(0.125, 0.875, 4), theta_star=theta_star, theta_star_t=np.zeros(4),
        theta_star_tt=np.zeros(4), k_v_y=np.full(5, 4.0), k_v_z=np.full(5, 4.0), residual_rel=1e-3,
        residual_abs=2e-3, iterations=3, solve_time=1e-4, solver="sweep", status=1, message="recorded before")
    raw = old.serialize_cdr(msg, msgtype)
    with pytest.raises(SerdeError):   # the current definition reads garbage as n_c_star's length
        typestore().deserialize_cdr(raw, msgtype)
    w = BagWriter(tmp_path / "old")
    w.add_topic("/soft_arm/outer_command", msgtype, schema=old_text)
    w.write("/soft_arm/outer_command", 5_000_000, raw)
    w.close()
    for bag in (tmp_path / "old", recover(tmp_path / "old")[0]):
        with Reader(bag) as reader:
            ts = typestore_of(reader.connections)
            (conn, _, data), = list(reader.messages())
            got = ts.deserialize_cdr(bytes(data), conn.msgtype)
        assert np.array_equal(got.theta_star, theta_star) and got.message == "recorded before"
        assert not hasattr(got, "n_c_star")
    assert diff(tmp_path / "old", tmp_path / "old_recovered")["equal"]
