"""``quadgs fly`` options the TUI refuses: one line, exit 2, and no log left behind.

Some are refused by the command line, the rest by the flight core when it builds the flight
(the link registry, the link's opener); either way the answer is the same.
"""

import pytest

from groundstation.cli.main import main


@pytest.mark.parametrize("argv, words", [
    (["fly", "--mavlink", "udpin:nowhere"],
     "not a UDP endpoint (udpin:HOST:PORT or udpout:HOST:PORT)"),
    (["fly", "--headless", "--mavlink", "tcp:127.0.0.1:5760"],
     "not a UDP endpoint (udpin:HOST:PORT or"),
    (["fly", "--headless", "--mavlink", "udpin:127.0.0.1:0", "--peer-timeout", "0.3"],
     "no answer from MAVLink vehicle on udpin:127.0.0.1:0 within 0.3 s"),
    (["fly", "--link", "ideal"], "--link ideal is for --headless"),
    (["fly", "--serial", "loop://", "--loss", "iid:p=0.1"], "--loss sets the embedded drone"),
    (["fly", "--headless", "--serial", "loop://", "--loss", "iid:p=0.1"], "--loss sets"),
    (["fly", "--serial", "loop://", "--mavlink", "udp:x"], "not allowed with argument"),
])
def test_refused_in_one_line_with_no_log_left(capsys, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and words in err
    assert not (tmp_path / "runs").exists()          # no log started for a refused flight
    # (a headless flight keeps no log unless asked; the TUI's refused start deletes its own)


def test_a_refused_flight_leaves_the_logs_already_there_alone(capsys, tmp_path):
    # the flight core refuses it after it has started; only what that start opened goes
    tlog = tmp_path / "old.tlog"
    tlog.touch()
    traffic = tmp_path / "old.serial.log"
    traffic.write_text("# an earlier flight's traffic\n")
    assert main(["fly", "--serial", "loop://", "--loss", "iid:p=0.1", "--log", str(tlog)]) == 2
    assert "--loss sets" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.serial.log", "old.tlog"]
    assert traffic.read_text() == "# an earlier flight's traffic\n"
