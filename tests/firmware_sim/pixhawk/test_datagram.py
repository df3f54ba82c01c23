"""The in-memory datagram link: whole datagrams, in order, on the simulation clock."""

from firmware_sim.pixhawk.datagram import MAX_DATAGRAM_BYTES, DatagramPipe
from firmware_sim.scheduler import Scheduler


def test_datagrams_arrive_whole_in_order_after_the_latency_and_wake_a_waiting_process():
    sched = Scheduler()
    pipe = DatagramPipe(sched, latency_us=1_500)
    woke = []

    def reader():
        while True:
            yield pipe.b.arrival
            woke.append((sched.now_us(), pipe.b.receive()))

    sched.spawn(reader())
    sched.run_until(10)
    pipe.a.send(b"one")
    pipe.a.send(b"two")
    sched.run_until(1_509)
    assert woke == []
    sched.run_until(1_510)
    assert woke == [(1_510, [b"one", b"two"])]
    assert (pipe.a.sent, pipe.b.received, pipe.b.bytes_received) == (2, 2, 6)


def test_both_directions_and_listeners_and_empty_or_oversized_datagrams_are_dropped():
    sched = Scheduler()
    pipe = DatagramPipe(sched)
    heard = []
    pipe.a.add_listener(lambda: heard.extend(pipe.a.receive()))
    assert pipe.b.send(b"back")
    assert not pipe.b.send(b"") and not pipe.b.send(b"x" * (MAX_DATAGRAM_BYTES + 1))
    sched.run_until(0)
    assert heard == [b"back"] and pipe.b.dropped == 2
