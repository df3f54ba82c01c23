"""``quadgs fly``: argument and peer errors, and the real-time loop on a fake clock."""

import json
import sys

import pytest

from groundstation.cli import fly
from groundstation.cli.main import main
from groundstation.links import transports
from protocol.preset import load_preset
from tests.groundstation.fake_peer import FakeGroundMcu, FakeWallClock


@pytest.fixture
def wall(monkeypatch):
    def install(mcu=None, **kw):
        clock = FakeWallClock(mcu, **kw)
        monkeypatch.setattr(fly, "_clock_ns", clock.now_ns)
        monkeypatch.setattr(fly, "_sleep", clock.sleep)
        if mcu is not None:
            monkeypatch.setattr(transports, "open_serial", lambda url, baud: mcu.host)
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
    assert "no answer from loop:// within 3 s" in err
    assert 3.0 <= clock.t_ns / 1e9 < 3.1


def test_a_missing_port_is_one_line_and_exit_2(capsys):
    assert main(["fly", "--headless", "--serial", "/dev/ttyUSB9"]) == 2
    assert "cannot open /dev/ttyUSB9: No such file or directory" in one_line_error(capsys)


@pytest.mark.parametrize("argv, module, needle", [
    (["fly", "--headless", "--keys", "t"], "groundstation.sim.embedded", "embedded"),
    (["fly"], "groundstation.tui.app", "TUI"),
])
def test_missing_delegates_are_one_line_and_exit_2(capsys, monkeypatch, argv, module, needle):
    monkeypatch.setitem(sys.modules, module, None)  # as if not written yet
    assert main(argv) == 2
    assert needle in one_line_error(capsys)


def test_a_delegate_gets_the_parsed_arguments(monkeypatch):
    seen = {}

    class Embedded:
        @staticmethod
        def fly_headless(args):
            seen.update(vars(args))
            return 0

    monkeypatch.setitem(sys.modules, "groundstation.sim.embedded", Embedded)
    assert main(["fly", "--headless", "--keys", "t,h", "--seed", "3", "--link", "nrf24"]) == 0
    assert seen["seed"] == 3 and seen["link"] == "nrf24" and seen["fmt"] == "binary"
    assert [k for _, k in seen["key_script"].presses] == ["t", "h"]


def test_headless_serial_flight_on_the_wall_loop(capsys, wall):
    mcu = FakeGroundMcu(load_preset("kth"))
    wall(mcu)
    assert main(["fly", "--headless", "--serial", "fake://", "--keys", "t,space,h,l",
                 "--json", "-"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["final_mode"] == "LANDED" and result["end_reason"] == "script done"
    assert result["serial"] == "fake://" and result["error"] is None
    for key in ("sent", "acked", "lost", "crc_errors", "resyncs", "failsafe_events"):
        assert key in result["link"]
    assert result["link"]["sent"] > 300 and mcu.host.closed


def test_ctrl_c_lands_and_a_second_stops(capsys, wall):
    mcu = FakeGroundMcu(load_preset("kth"))
    wall(mcu, interrupt_at_s=[4.0])
    assert main(["fly", "--headless", "--serial", "fake://", "--keys", "t"]) == 0
    out = capsys.readouterr()
    assert "landing (Ctrl+C again" in out.err
    assert "LANDED" in out.out and "(quit)" in out.out and mcu.plant.on_ground
    mcu2 = FakeGroundMcu(load_preset("kth"))
    wall(mcu2, interrupt_at_s=[4.0, 4.5])
    assert main(["fly", "--headless", "--serial", "fake://", "--keys", "t"]) == 0
    assert "(interrupted)" in capsys.readouterr().out


def test_a_port_closing_mid_flight_still_writes_the_result(capsys, wall, tmp_path):
    mcu = FakeGroundMcu(load_preset("kth"))
    wall(mcu, close_at_s=3.0)
    out = tmp_path / "r.json"
    assert main(["fly", "--headless", "--serial", "fake://", "--keys", "t",
                 "--json", str(out)]) == 2
    assert "peer closed" in capsys.readouterr().err
    result = json.loads(out.read_text())
    assert result["end_reason"] == "peer closed" and "peer closed" in result["error"]
