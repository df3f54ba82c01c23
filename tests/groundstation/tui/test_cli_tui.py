"""``quadgs fly`` options the TUI refuses: one line, exit 2, before anything starts."""

import pytest

from groundstation.cli.main import main


@pytest.mark.parametrize("argv, words", [
    (["fly", "--mavlink", "udpin:127.0.0.1:14550"], "MAVLink (Pixhawk-class) vehicles are not"),
    (["fly", "--headless", "--mavlink", "udpin:127.0.0.1:14550"], "not available yet"),
    (["fly", "--link", "ideal"], "--link ideal is for --headless"),
    (["fly", "--serial", "loop://", "--loss", "iid:p=0.1"], "--loss sets the embedded drone"),
    (["fly", "--headless", "--serial", "loop://", "--loss", "iid:p=0.1"], "--loss sets"),
    (["fly", "--serial", "loop://", "--mavlink", "udp:x"], "not allowed with argument"),
])
def test_refused_before_anything_starts(capsys, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and words in err
    assert not (tmp_path / "runs").exists()          # no log started for a refused flight
