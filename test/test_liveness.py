"""core.liveness: a lost publisher is back on its liveliness event, on a message made after the
loss, or on a new publisher of the same node in the graph; never on the frozen one's own ids,
and never on another node's (a bag player)."""
from glocdiff_ros.core.liveness import PublisherLiveness


class Steady:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _watch(graph, steady=None):
    return PublisherLiveness(lambda: sorted(graph), poll_period=0.25, steady=steady or Steady())


def _lost(graph):
    """A watch on `graph`'s publishers, seen alive at 0 s and lost at 1 s; and its steady clock."""
    steady = Steady()
    w = _watch(graph, steady)
    w.liveliness(1, 1, 0.0)
    assert w.liveliness(0, -1, 1.0) == "lost"
    return w, steady


def test_only_a_drop_of_the_alive_count_to_none_is_a_loss():
    w = _watch({(b"a", "/policy_node")})
    assert w.liveliness(0, 0, 1.0) is None and not w.lost, "a writer just matched, never seen alive"
    assert w.liveliness(1, 1, 1.1) is None and w.seen
    assert w.liveliness(0, 0, 1.5) is None and not w.lost, "a second writer matched, not yet asserted"
    assert w.liveliness(0, -1, 2.0) == "lost" and w.lost
    assert w.liveliness(0, -1, 2.1) is None, "a second loss event is no new change"
    assert w.liveliness(1, 1, 3.0) == "back" and not w.lost


def test_a_message_seen_counts_as_alive_before_any_event():
    w = _watch({(b"a", "/policy_node")})
    assert w.message(0.5) is None and w.seen
    assert w.liveliness(0, -1, 1.0) == "lost"


def test_only_a_message_made_after_the_loss_brings_it_back():
    w = _watch({(b"a", "/policy_node")})
    w.liveliness(1, 1, 0.0)
    w.liveliness(0, -1, 5.0)
    assert w.message(4.9) is None and w.lost, "a message queued before the loss is no proof"
    assert w.message(5.2) == "back" and not w.lost


def test_a_respawned_publisher_is_found_in_the_graph_when_its_event_never_comes():
    graph, steady = {(b"old", "/policy_node")}, Steady()
    w = _watch(graph, steady)
    w.liveliness(1, 1, 0.0)
    assert w.liveliness(0, -1, 10.0) == "lost"
    steady.t = 0.3
    assert w.poll() is None, "a frozen process keeps its ids: still lost"
    graph.add((b"new", "/policy_node"))
    steady.t = 0.4
    assert w.poll() is None, "polled 0.1 s ago: the graph is not asked again yet"
    steady.t = 0.6
    assert w.poll() == "back" and not w.lost
    assert w.liveliness(0, 0, 10.7) is None and not w.lost, "the respawn's own match event is no loss"


def test_another_nodes_publisher_does_not_bring_a_frozen_one_back():
    graph = {(b"old", "/policy_node")}
    w, steady = _lost(graph)
    graph.add((b"bag", "/rosbag2_player"))
    steady.t = 1.0
    assert w.poll() is None and w.lost


def test_the_graph_is_asked_at_most_every_poll_period_and_not_at_all_while_alive():
    asked, steady = [], Steady()
    w = PublisherLiveness(lambda: asked.append(1) or [(b"a", "/policy_node")], poll_period=0.25, steady=steady)
    w.liveliness(1, 1, 0.0)
    n = len(asked)
    steady.t = 1.0
    assert w.poll() is None and len(asked) == n, "alive: no graph query"
    w.liveliness(0, -1, 2.0)
    n = len(asked)
    for t in (1.05, 1.1, 1.2):
        steady.t = t
        w.poll()
    assert len(asked) == n, "within the first poll period"
    steady.t = 1.3
    w.poll()
    assert len(asked) == n + 1


def test_a_publisher_gone_from_the_graph_is_not_mistaken_for_a_new_one():
    graph = {(b"old", "/policy_node"), (b"bag", "/player")}
    w, steady = _lost(graph)
    graph.discard((b"old", "/policy_node"))
    steady.t = 2.0
    assert w.poll() is None and w.lost
