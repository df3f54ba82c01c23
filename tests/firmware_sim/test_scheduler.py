"""The simulation kernel: ordering, periodic rates, blocking processes, worlds, pacing."""

from firmware_sim.scheduler import Scheduler, WallPacer, s_to_us


def test_periodic_tasks_run_at_their_rates_in_lockstep():
    sched = Scheduler()
    fast, slow = [], []
    sched.every(1_000, fast.append)
    sched.every(10_000, slow.append, phase_us=500)
    sched.run_until(s_to_us(0.1))
    assert fast == list(range(0, 100_001, 1_000))
    assert slow == list(range(500, 100_001, 10_000))
    assert sched.now_us() == 100_000


def test_ties_run_by_priority_then_insertion_order():
    sched = Scheduler()
    order = []
    sched.at(5, lambda t: order.append("b"), priority=1)
    sched.at(5, lambda t: order.append("c"), priority=1)
    sched.at(5, lambda t: order.append("a"), priority=0)
    sched.run_until(10)
    assert order == ["a", "b", "c"]


def test_a_blocking_process_delays_what_it_does_next():
    sched = Scheduler()
    log = []

    def loop():
        for _ in range(3):
            log.append(("start", sched.now_us()))
            yield 3_100          # e.g. a radio write that blocks 3.1 ms
            log.append(("done", sched.now_us()))
            yield 10_000 - 3_100

    sched.spawn(loop())
    sched.run_until(30_000)
    assert log == [("start", 0), ("done", 3_100), ("start", 10_000), ("done", 13_100),
                   ("start", 20_000), ("done", 23_100)]


def test_signal_wakes_a_waiting_process_at_the_time_it_fires():
    sched = Scheduler()
    sig = sched.signal("rx")
    woke = []

    def waiter():
        yield sig
        woke.append(sched.now_us())

    sched.spawn(waiter())
    sched.at(1234, lambda t: sig.fire())
    sched.run_until(5000)
    assert woke == [1234]


def test_worlds_are_advanced_before_each_event_and_to_the_end():
    sched = Scheduler()
    seen = []

    class Recorder:
        t_us = 0

        def advance_to(self, t_us):
            assert t_us >= self.t_us
            self.t_us = t_us

    world = Recorder()
    sched.add_world(world)
    sched.every(2_500, lambda t: seen.append((t, world.t_us)))
    sched.run_until(6_000)
    assert seen == [(0, 0), (2_500, 2_500), (5_000, 5_000)]
    assert world.t_us == 6_000


def test_cancelled_task_stops_repeating():
    sched = Scheduler()
    runs = []
    task = sched.every(1_000, runs.append)
    sched.at(3_500, lambda t: task.cancel())
    sched.run_until(10_000)
    assert runs == [0, 1_000, 2_000, 3_000]


def test_pacer_sleeps_to_the_wall_clock_and_reports_lateness():
    wall_ns = [0]
    slept = []

    def fake_sleep(s):
        slept.append(s)
        wall_ns[0] += int(s * 1e9)

    pacer = WallPacer(speed=2.0, sleep=fake_sleep, monotonic_ns=lambda: wall_ns[0])
    sched = Scheduler()
    sched.every(100_000, lambda t: None)
    sched.run_until(300_000, pacer)
    # 0.3 simulated seconds at 2x real time take 0.15 wall seconds.
    assert abs(sum(slept) - 0.15) < 1e-9
    assert sched.stats.late_events == 0


class ScriptedPacer:
    """A pacer that never sleeps: each wait reports the next scripted lateness, µs."""

    def __init__(self, lateness_us):
        self._lateness = iter(lateness_us)

    def start(self, sim_now_us):
        pass

    def wait_until(self, sim_t_us):
        return next(self._lateness)


def test_every_paced_event_lands_in_one_lateness_bin():
    from firmware_sim.scheduler import LATE_BIN_LABELS_MS

    lateness = [0, 999, 1_000,              # on time: not later than the late threshold
                1_001, 2_000,               # 1-2 ms
                2_001, 4_999, 5_000,        # 2-5
                9_000,                      # 5-10
                10_001,                     # 10-20
                49_999,                     # 20-50
                100_000,                    # 50-100
                100_001, 2_500_000]         # >100
    sched = Scheduler()
    sched.every(1_000, lambda t: None)
    sched.run_until(1_000 * (len(lateness) - 1), ScriptedPacer(lateness))
    hist = dict(zip(LATE_BIN_LABELS_MS, sched.stats.late_histogram, strict=True))
    assert hist == {"<=1": 3, "1-2": 2, "2-5": 3, "5-10": 1, "10-20": 1, "20-50": 1,
                    "50-100": 1, ">100": 2}
    assert sum(sched.stats.late_histogram) == sched.stats.events == len(lateness)
    assert sum(sched.stats.late_histogram[1:]) == sched.stats.late_events == 11
    assert sched.stats.late_us_max == 2_500_000


def test_lockstep_runs_are_not_paced_and_bin_nothing():
    sched = Scheduler()
    sched.every(1_000, lambda t: None)
    sched.run_until(50_000)
    assert sched.stats.events == 51 and sum(sched.stats.late_histogram) == 0


def test_call_at_runs_in_time_priority_and_insertion_order_without_the_worlds():
    sched = Scheduler()
    order = []

    class Recorder:
        t_us = 0

        def advance_to(self, t_us):
            self.t_us = t_us

    world = Recorder()
    sched.add_world(world)
    sched.at(700, lambda t: order.append(("at", t)), priority=1, world=False)
    sched.call_at(700, lambda t: order.append(("call b", t, world.t_us)), priority=1)
    sched.call_at(700, lambda t: order.append(("call a", t)), priority=0)
    sched.call_at(300, lambda t: sched.call_at(100, lambda t2: order.append(("late", t2))))
    sched.run_until(1_000)
    # one asked for in the past runs now, never before; the world is left where it was
    assert order == [("late", 300), ("call a", 700), ("at", 700), ("call b", 700, 0)]
    assert world.t_us == 1_000
