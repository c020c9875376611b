"""core.liveness: a lost publisher is back on its liveliness event, on a message made after the
loss, or on a publisher the graph did not hold at the loss, never on the frozen one's own ids."""
from glocdiff_ros.core.liveness import PublisherLiveness


def _watch(graph):
    return PublisherLiveness(lambda: list(graph), poll_period=0.25)


def test_a_writer_just_matched_and_not_yet_alive_is_not_a_loss():
    w = _watch({b"a"})
    assert w.liveliness(0, 1.0) is None and not w.lost
    assert w.liveliness(1, 1.1) is None and w.seen
    assert w.liveliness(0, 2.0) == "lost" and w.lost
    assert w.liveliness(0, 2.1) is None, "a second loss event is no new change"
    assert w.liveliness(1, 3.0) == "back" and not w.lost


def test_a_message_seen_counts_as_alive_before_any_event():
    w = _watch({b"a"})
    assert w.message(0.5) is None and w.seen
    assert w.liveliness(0, 1.0) == "lost"


def test_only_a_message_made_after_the_loss_brings_it_back():
    w = _watch({b"a"})
    w.liveliness(1, 0.0)
    w.liveliness(0, 5.0)
    assert w.message(4.9) is None and w.lost, "a message queued before the loss is no proof"
    assert w.message(5.2) == "back" and not w.lost


def test_a_respawned_publisher_is_found_in_the_graph_when_its_event_never_comes():
    graph = {b"old"}
    w = _watch(graph)
    w.liveliness(1, 0.0)
    assert w.liveliness(0, 10.0) == "lost"
    assert w.poll(10.3) is None, "a frozen process keeps its ids: still lost"
    graph.add(b"new")
    assert w.poll(10.4) is None, "polled 0.1 s ago: the graph is not asked again yet"
    assert w.poll(10.6) == "back" and not w.lost
    assert w.poll(11.0) is None


def test_the_graph_is_asked_at_most_every_poll_period_and_not_at_all_while_alive():
    asked = []
    w = PublisherLiveness(lambda: asked.append(1) or [b"a"], poll_period=0.25)
    w.liveliness(1, 0.0)
    assert w.poll(1.0) is None and not asked, "alive: no graph query"
    w.liveliness(0, 2.0)
    n = len(asked)
    for t in (2.05, 2.1, 2.2):
        w.poll(t)
    assert len(asked) == n, "within the first poll period"
    w.poll(2.3)
    assert len(asked) == n + 1
    w.poll(0.5)                  # a clock gone back (a simulator reset) polls at once
    assert len(asked) == n + 2


def test_a_publisher_gone_from_the_graph_is_not_mistaken_for_a_new_one():
    graph = {b"old", b"bag"}
    w = _watch(graph)
    w.liveliness(1, 0.0)
    w.liveliness(0, 1.0)
    graph.discard(b"old")
    assert w.poll(2.0) is None and w.lost
