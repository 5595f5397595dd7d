"""Who sent a message (soft_arm_common/sources.py), on a stand-in graph: a GID is named from the
graph's endpoint info, ours only for the graph's node in our namespace; a GID whose node has no
name yet is waited for once, then refused without waiting (a plain DDS writer cannot stall a
node by flooding), and named once discovery knows it."""
from types import SimpleNamespace

from soft_arm_common import sources
from soft_arm_common.sources import SourceCheck, announce


class Graph:
    def __init__(self):
        self.infos = []
        self.queries = 0

    def get_namespace(self):
        return "/soft_arm"

    def get_publishers_info_by_topic(self, topic):
        self.queries += 1
        return list(self.infos)


def _info(name, ns, gid):
    return SimpleNamespace(node_name=name, node_namespace=ns, endpoint_gid=list(gid))


def _check(graph, sources_=("soft_arm_sim",)):
    c = object.__new__(SourceCheck)
    c.node, c.sources, c.topic = graph, sources_, "/soft_arm/state"
    c.verdicts, c.unnamed = {}, {}
    return c


def test_only_the_graphs_node_in_our_namespace_is_ours():
    g = Graph()
    sim, stranger, elsewhere = bytes([1] * 16), bytes([2] * 16), bytes([3] * 16)
    g.infos = [_info("soft_arm_sim", "/soft_arm", sim), _info("stranger", "/", stranger),
               _info("soft_arm_sim", "/other", elsewhere)]
    c = _check(g)
    assert c.who(sim) == ("/soft_arm/soft_arm_sim", True)
    assert c.who(stranger) == ("/stranger", False)
    assert c.who(elsewhere) == ("/other/soft_arm_sim", False)
    assert c.who(None)[1] is False


def test_a_gid_without_a_node_name_is_waited_for_once_then_refused_at_once_until_named(monkeypatch):
    import time

    monkeypatch.setattr(sources, "NAME_WAIT", 0.2)
    monkeypatch.setattr(sources, "RECHECK", 0.3)
    g = Graph()
    raw = bytes([7] * 16)
    g.infos = [_info(sources.UNKNOWN_NODE, "/", raw)]
    c = _check(g)
    t0 = time.monotonic()
    assert c.who(raw)[1] is False and time.monotonic() - t0 >= 0.2      # waited once
    q = g.queries
    t0 = time.monotonic()
    for _ in range(1000):                                                 # a flood: no waits, no queries
        assert c.who(raw)[1] is False
    assert time.monotonic() - t0 < 0.1 and g.queries == q
    g.infos = [_info("soft_arm_sim", "/soft_arm", raw)]                   # discovery caught up
    time.sleep(0.35)
    assert c.who(raw) == ("/soft_arm/soft_arm_sim", True)


def test_refusals_are_announced_the_first_times_then_at_powers_of_ten():
    assert [n for n in range(1, 20001) if announce(n)] == [1, 2, 3, 10, 100, 1000, 10000]


def test_a_message_without_a_twin_copy_is_ours_only_if_every_publisher_on_the_topic_is(monkeypatch):
    monkeypatch.setattr(sources, "NAME_WAIT", 0.05)
    g = Graph()
    sim, stranger = bytes([1] * 16), bytes([2] * 16)
    c = _check(g)
    g.infos = [_info("soft_arm_sim", "/soft_arm", sim)]
    assert c.unpaired_sender() == ("/soft_arm/soft_arm_sim", True)
    g.infos = [_info("soft_arm_sim", "/soft_arm", sim), _info("stranger", "/", stranger)]
    assert c.unpaired_sender() == c.who(None) and c.unpaired_sender()[1] is False
    g.infos = [_info("soft_arm_sim", "/soft_arm", sim), _info(sources.UNKNOWN_NODE, "/", stranger)]
    assert c.unpaired_sender()[1] is False          # a publisher not named yet: not known to be ours
    g.infos = [_info("soft_arm_sim", "/other", sim)]
    assert c.unpaired_sender()[1] is False          # our node's name in another namespace
    g.infos = []
    assert c.unpaired_sender()[1] is False          # nobody known on the topic
