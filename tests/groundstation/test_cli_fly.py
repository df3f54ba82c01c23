"""``quadgs fly``: argument and peer errors, the headless flight on each kind of link, and the
real-time loop on a fake wall clock."""

import functools
import json

import pytest

from groundstation import flight
from groundstation.cli.main import main
from groundstation.links import serial_open
from groundstation.loop_timing import LoopTimer
from protocol.errors import ConfigError
from protocol.preset import load_preset
from tests.groundstation.fake_peer import FakeGroundMcu, FakeWallClock

PORT = "/dev/ttyFAKE0"
#: A flight on the fake clock that never ended would spin for ever: end it at the latest here.
SAFETY = ("--duration", "30")


@pytest.fixture
def wall(monkeypatch):
    """Real-time ``fly`` on a fake wall clock: the serial link's loop and the flight's loop
    timer run on it, and a fake ground MCU (when given) is the port behind any serial URL."""
    def install(mcu=None, **kw):
        clock = FakeWallClock(mcu, **kw)
        monkeypatch.setattr(serial_open, "WallClock", clock.wall_clock)
        monkeypatch.setattr(flight, "LoopTimer",
                            functools.partial(LoopTimer, clock_ns=clock.now_ns))
        if mcu is not None:
            monkeypatch.setattr(serial_open, "open_serial", lambda url, baud: mcu.host)
        return clock
    return install


def one_line_error(capsys):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize("argv", [
    ["fly", "--headless", "--keys", "t,jump,l", "--serial", "loop://"],
    ["fly", "--headless", "--keys", "t,jump,l"],
    ["fly", "--keys", "t,jump,l"],
])
def test_bad_keys_exit_2_naming_the_token(capsys, argv):
    assert main(argv) == 2
    err = one_line_error(capsys)
    assert "'jump'" in err and "unknown key" in err


def test_nobody_answering_on_loop_is_one_line_and_exit_2(capsys, wall):
    clock = wall()
    assert main(["fly", "--headless", "--serial", "loop://", "--keys", "t"]) == 2
    err = one_line_error(capsys)
    assert "no answer from loop:// @ 115200 baud within 3 s" in err
    assert 3.0 <= clock.t_ns / 1e9 < 3.1


def test_a_missing_port_is_one_line_and_exit_2(capsys):
    assert main(["fly", "--headless", "--serial", "/dev/ttyUSB9"]) == 2
    assert "cannot open /dev/ttyUSB9: No such file or directory" in one_line_error(capsys)


def test_a_link_nobody_has_built_is_one_line_and_exit_2(capsys):
    assert main(["fly", "--headless", "--serial", "tcp:127.0.0.1:5760", "--keys", "t"]) == 2
    assert "no vehicle link for tcp:" in one_line_error(capsys)


def test_the_flight_gets_the_parsed_arguments(monkeypatch, capsys):
    seen = []

    def build_flight(spec, **kw):
        seen.append(spec)
        raise ConfigError("stop here")

    monkeypatch.setattr(flight, "build_flight", build_flight)
    assert main(["fly", "--headless", "--keys", "t,h", "--seed", "3", "--link", "ideal",
                 "--estimator", "truth"]) == 2
    assert "stop here" in one_line_error(capsys)
    (spec,) = seen
    assert spec.url == "embedded:ideal" and spec.sim.seed == 3 and spec.sim.estimator == "truth"
    assert spec.fmt is None                     # no --format: follow the peer
    assert [k for _, k in spec.script.presses] == ["t", "h"]
    assert not spec.realtime and spec.peer_timeout_s == 3.0 and spec.log_path is None


def test_headless_without_a_port_flies_the_embedded_drone_in_lockstep(capsys):
    assert main(["fly", "--headless", "--keys", "t", "--duration", "2", "--json", "-"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["url"] == "embedded:nrf24" and result["end_reason"] == "duration"
    assert result["duration_s"] == pytest.approx(2.0) and result["max_alt_m"] > 0.3
    assert result["loop"] is None and result["error"] is None     # lockstep: no loop timing
    assert result["sim_rtf"] > 1.0


def test_headless_serial_flight_on_the_wall_loop(capsys, wall):
    mcu = FakeGroundMcu(load_preset("kth"))
    wall(mcu)
    assert main(["fly", "--headless", "--serial", PORT, *SAFETY, "--keys", "t,space,h,l",
                 "--json", "-"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["final_mode"] == "LANDED" and result["end_reason"] == "script done"
    assert result["url"] == PORT and result["vehicle"] == f"{PORT} @ 115200 baud"
    assert result["error"] is None
    for key in ("sent", "acked", "lost", "crc_errors", "resyncs", "failsafe_events"):
        assert key in result["link"]
    assert result["link"]["kind"] == "serial" and result["link"]["format"] == "binary"
    assert result["link"]["sent"] > 300 and mcu.host.closed


def test_the_headless_result_carries_the_loop_timing(capsys, wall):
    wall(FakeGroundMcu(load_preset("kth")))
    assert main(["fly", "--headless", "--serial", PORT, *SAFETY, "--keys", "t,space,h,l",
                 "--json", "-"]) == 0
    result = json.loads(capsys.readouterr().out)
    loop = result["loop"]
    # a state every 10 ms, each answered at once (the fake clock stands still in a poll)
    for key in ("p50", "p99", "max"):
        assert loop["interval_ms"][key] == pytest.approx(10.0, abs=0.01)
        assert loop["latency_ms"][key] == 0.0
    assert loop["late_cycles"] == 0 and loop["outages"] == 0
    assert loop["answers"] == result["link"]["sent"]


def test_an_ascii_peer_is_followed_and_a_pinned_format_refuses_it(capsys, wall, tmp_path):
    wall(FakeGroundMcu(load_preset("kth"), fmt="ascii"))
    assert main(["fly", "--headless", "--serial", PORT, *SAFETY, "--keys", "t,wait:3,l",
                 "--json", "-"]) == 0
    out = capsys.readouterr()
    assert "the ground MCU speaks ascii (its state frames): following it" in out.err
    result = json.loads(out.out)
    assert result["final_mode"] == "LANDED" and result["link"]["format"] == "ascii"
    wall(FakeGroundMcu(load_preset("kth"), fmt="ascii"))
    path = tmp_path / "r.json"
    assert main(["fly", "--headless", "--serial", PORT, *SAFETY, "--format", "binary", "--keys",
                 "t,wait:3,l", "--json", str(path)]) == 2
    err = one_line_error(capsys)
    assert "speaks ascii" in err and "asked for binary" in err
    result = json.loads(path.read_text())
    assert result["end_reason"] == "link refused" and result["duration_s"] < 0.1


def test_ctrl_c_lands_and_a_second_kills_and_stops(capsys, wall, tmp_path):
    mcu = FakeGroundMcu(load_preset("kth"))
    wall(mcu, interrupt_at_s=[4.0])
    assert main(["fly", "--headless", "--serial", PORT, *SAFETY, "--keys", "t"]) == 0
    out = capsys.readouterr()
    assert "landing (Ctrl+C again" in out.err
    assert "LANDED" in out.out and "(quit)" in out.out and mcu.plant.on_ground
    mcu2 = FakeGroundMcu(load_preset("kth"))
    wall(mcu2, interrupt_at_s=[4.0, 4.5])
    path = tmp_path / "r.json"
    assert main(["fly", "--headless", "--serial", PORT, *SAFETY, "--keys", "t",
                 "--json", str(path)]) == 0
    out = capsys.readouterr()
    assert "(Ctrl+C)" in out.out and "motors killed, stopping" in out.err
    result = json.loads(path.read_text())
    assert result["end_reason"] == "Ctrl+C" and result["final_mode"] == "KILL"
    assert result["duration_s"] >= 4.7          # answered through the 0.2 s kill hold
    assert [k["key"] for k in result["keys"]] == ["t", "esc", "k", "k"]
    assert mcu2.commands[-1][1] == "kill" and not mcu2.armed


def test_a_port_closing_mid_flight_still_writes_the_result(capsys, wall, tmp_path):
    mcu = FakeGroundMcu(load_preset("kth"))
    wall(mcu, close_at_s=3.0)
    out = tmp_path / "r.json"
    assert main(["fly", "--headless", "--serial", PORT, *SAFETY, "--keys", "t",
                 "--json", str(out)]) == 2
    assert "peer closed" in one_line_error(capsys)
    result = json.loads(out.read_text())
    assert result["end_reason"] == "peer closed" and "peer closed" in result["error"]
