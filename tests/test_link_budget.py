"""A link's telemetry budget (autopilot/link_budget.py, PX4's MAV_x_RATE), on a clock of our own.

Streams are thinned by one factor so that they and the replies fit the budget; every stream keeps
its share; replies are never thinned; an idle link and a fast link adapt within a window; a
budget that is enough thins nothing. Then the daemon's link: replies always go out, samples as
the budget admits, and 0 means no budget at all.
"""
import socket

import pytest

from autopilot.daemon import GcsLink
from autopilot.link_budget import MIN_FACTOR, WINDOW_S, LinkBudget


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def _offer(budget, clock, streams, seconds, replies_per_s=0, reply_bytes=0):
    """Offer ``streams`` ({key: (rate per s of wall time, bytes)}) for ``seconds``, at 1 ms
    ticks; returns the bytes sent per stream in the last half."""
    sent = {key: 0 for key in streams}
    ticks = int(round(seconds * 1000))
    for tick in range(ticks):
        clock.now = tick * 0.001
        for key, (rate, size) in streams.items():
            every = max(1, round(1000 / rate))
            if tick % every == 0 and budget.admit(key, size) and tick >= ticks // 2:
                sent[key] += size
        if replies_per_s and tick % round(1000 / replies_per_s) == 0:
            budget.reply(reply_bytes)
    return {key: total / (seconds / 2) for key, total in sent.items()}


def test_streams_are_thinned_to_the_budget_in_proportion():
    clock = Clock()
    budget = LinkBudget(30_000, clock=clock)
    # Streams of a fast SITL: 1000 ATTITUDE/s of 40 bytes, 500 ACTUATOR_OUTPUT_STATUS/s, relayed truth.
    streams = {"att": (1000, 40), "act": (500, 28), "truth": (250, 111)}
    offered = sum(rate * size for rate, size in streams.values())
    assert offered > 2.5 * 30_000
    rates = _offer(budget, clock, streams, 4.0)
    total = sum(rates.values())
    assert 0.9 * 30_000 <= total <= 1.1 * 30_000, rates
    factor = budget.factor
    for key, (rate, size) in streams.items():
        # Each stream keeps its share of what it offered.
        assert rates[key] == pytest.approx(factor * rate * size, rel=0.1), (key, rates)


def test_replies_take_from_the_budget_and_are_never_thinned():
    clock = Clock()
    budget = LinkBudget(30_000, clock=clock)
    rates = _offer(budget, clock, {"att": (1000, 40)}, 4.0, replies_per_s=100, reply_bytes=100)
    # 10 kB/s of replies leave 20 kB/s for the stream.
    assert rates["att"] == pytest.approx(20_000, rel=0.1)


def test_a_budget_that_suffices_thins_nothing():
    clock = Clock()
    budget = LinkBudget(30_000, clock=clock)
    rates = _offer(budget, clock, {"att": (50, 40), "act": (100, 28)}, 2.0)
    assert budget.factor == 1.0
    assert rates == {"att": 50 * 40, "act": 100 * 28}


def test_the_factor_follows_the_speed_and_has_a_floor():
    clock = Clock()
    budget = LinkBudget(30_000, clock=clock)
    _offer(budget, clock, {"att": (1000, 300)}, 1.0)          # 300 kB/s offered
    assert budget.factor == pytest.approx(0.1, rel=0.1)
    slow = Clock()
    budget = LinkBudget(1_000, clock=slow)
    _offer(budget, slow, {"att": (1000, 1000)}, 1.0)          # 1 MB/s into 1 kB/s
    assert budget.factor == MIN_FACTOR
    # The simulation slows to real time: within a window or two the streams are whole again.
    clock = Clock()
    budget = LinkBudget(30_000, clock=clock)
    _offer(budget, clock, {"att": (1000, 300)}, 1.0)
    for tick in range(int(3 * WINDOW_S * 1000)):
        clock.now = 1.0 + tick * 0.001
        if tick % 20 == 0:
            budget.admit("att", 40)
    assert budget.factor == 1.0


def test_a_rise_in_what_is_offered_does_not_overshoot_the_budget():
    """The factor is set from the window before; when the SITL speeds up tenfold (a busy
    machine's stall ending), the window's allowance holds the link to its budget meanwhile."""
    clock = Clock()
    budget = LinkBudget(10_000, clock=clock)
    sent_by_window = {}
    for tick in range(3000):                        # 1 ms ticks: 1.5 s slow, then 1.5 s fast
        clock.now = tick * 0.001
        for _ in range(1 if tick < 1500 else 10):   # 50 then 500 kB/s offered, 50 B samples
            if budget.admit("att", 50):
                window = int(clock.now / WINDOW_S + 1e-9)
                sent_by_window[window] = sent_by_window.get(window, 0) + 50
    assert budget.factor == pytest.approx(10_000 / 500_000, rel=0.1)   # it follows, a window late
    # (this count's windows and the budget's can be a tick apart: one sample of slack)
    assert max(sent_by_window.values()) <= 10_000 * WINDOW_S + 50, sent_by_window   # 5950 uncapped
    after = [sent_by_window.get(w, 0) for w in range(16, 30)]            # the fast windows
    assert min(after) >= 0.8 * 10_000 * WINDOW_S, after


def test_a_budget_is_positive():
    with pytest.raises(ValueError):
        LinkBudget(0)


def test_a_daemon_link_sends_replies_always_and_samples_as_admitted():
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(0.2)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.bind(("127.0.0.1", 0))
    link = GcsLink("qgc", sender, receiver.getsockname()[1], rate_bytes_s=1_000)
    assert link.budget is not None and link.budget.rate_bytes_s == 1_000
    clock = Clock()
    link.budget = LinkBudget(1_000, clock=clock)
    try:
        for tick in range(1000):                      # 1 s: 100 kB offered into 1 kB/s
            clock.now = tick * 0.001
            link.send_stream(b"x" * 100, "att")
            if tick % 100 == 0:
                link.send(b"reply")                   # 10 replies: never thinned
        got = []
        while True:
            try:
                got.append(receiver.recv(2048))
            except socket.timeout:
                break
        samples = sum(1 for d in got if d != b"reply")
        assert got.count(b"reply") == 10
        # Every window holds to the budget, the first one too (nothing is measured yet, the
        # window's allowance caps it): 1 kB/s of 100-byte samples is 10 in the second. Before the
        # cap the first window went whole: 100 samples, 10 kB in 0.1 s.
        assert 8 <= samples <= 10, samples
        link.set_rate(0)
        assert link.budget is None                     # 0: no budget
    finally:
        sender.close()
        receiver.close()
