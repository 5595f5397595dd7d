"""The recorder node's bag bookkeeping (recorder_node.py), without a graph: the order of events
that a loaded machine makes (the recorder's own event before the graph's events topic is
discovered) leaves every event readable."""
from types import SimpleNamespace

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.task import Future
from soft_arm_bringup.bag import BagWriter, typestore
from soft_arm_bringup.bag.writer import qos_from_rclpy
from soft_arm_bringup.recorder_node import EVENT_TYPE, RecorderNode

EVENTS = "/soft_arm/events"


def _recorder(bag):
    """What own_event and add_topic use of a RecorderNode: its bag, name, namespace and clock."""
    return SimpleNamespace(bag=bag, get_namespace=lambda: "/soft_arm", get_name=lambda: "recorder",
                           last_stamp=5 * 10**7, done=Future(), own_events=0)


def test_the_recorders_own_event_before_the_graphs_events_are_discovered_leaves_both_readable(tmp_path):
    """CI lost every event of a bag this way: the recorder's event (a foreign topic capped, 50 ms
    in) added the events topic with its own QoS; discovery then rewrote metadata.yaml's QoS for
    the graph's publishers, and rosbags, which pairs a topic with the MCAP channel of the same
    QoS, read none of them."""
    from rosbags.rosbag2 import Reader
    from soft_arm_msgs.msg import SimEvent

    path = tmp_path / "bag"
    with BagWriter(path) as bag:
        rec = _recorder(bag)
        RecorderNode.own_event(rec, 1, "foreign_topic_capped", "/stranger/flood: capped")
        graph_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.VOLATILE)   # not EVENTS_QOS: the publishers'
        RecorderNode.add_topic(rec, EVENTS, EVENT_TYPE, [qos_from_rclpy(graph_qos)])
        ev = SimEvent(level=0, source="sim", code="end", text="the run ended")
        bag.write(EVENTS, 10**9, serialize_message(ev))
    assert rec.own_events == 1
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == EVENTS]
        assert len(conns) == 1 and conns[0].msgcount == 2, [(c.topic, c.msgcount) for c in reader.connections]
        ts = typestore()
        codes = [ts.deserialize_cdr(raw, c.msgtype).code for c, _, raw in reader.messages(connections=conns)]
    assert codes == ["foreign_topic_capped", "end"]
