"""Key scripts (DESIGN.md §5) and key names."""

import pytest

from groundstation.teleop.keymap import Action, action_for_key, canonical_key
from groundstation.teleop.script import parse_key_script
from protocol.errors import ConfigError


def test_design_example_expands_with_one_second_after_each_key():
    s = parse_key_script("t,space*5,w*3,h,l")
    keys = [k for _, k in s.presses]
    assert keys == ["t"] + ["space"] * 5 + ["w"] * 3 + ["h", "l"]
    assert [t for t, _ in s.presses] == [k * 1_000_000 for k in range(11)]
    assert s.duration_us == 11_000_000


def test_wait_and_key_interval_and_spelling():
    s = parse_key_script(" T , wait:2.5, Space*2 ,ESC,escape", key_interval_s=0.5)
    assert s.presses == ((0, "t"), (3_000_000, "space"), (3_500_000, "space"),
                         (4_000_000, "esc"), (4_500_000, "esc"))
    assert s.duration_us == 5_000_000


def test_due_hands_out_presses_once_in_order():
    s = parse_key_script("t,h,l", key_interval_s=1.0)
    i, keys = s.due(0, 1_500_000)
    assert (i, keys) == (2, ["t", "h"])
    assert s.due(i, 1_500_000) == (2, [])
    assert s.due(i, 2_000_000) == (3, ["l"])


def test_an_empty_script_has_no_presses():
    assert parse_key_script("").presses == ()


@pytest.mark.parametrize("text, token", [
    ("t,x,h", "'x'"), ("t,,h", "''"), ("w*0", "'w*0'"), ("w*-1", "'w*-1'"),
    ("w*x", "'w*x'"), ("w*³", "'w*³'"), ("wait:soon", "'wait:soon'"), ("wait:-1", "'wait:-1'"),
    ("wait:nan", "'wait:nan'"), ("*3", "'*3'"), ("w*2000", "'w*2000'"),
])
def test_bad_tokens_are_named_in_one_line(text, token):
    with pytest.raises(ConfigError) as info:
        parse_key_script(text)
    message = str(info.value)
    assert token in message and "\n" not in message


def test_bad_key_interval():
    with pytest.raises(ConfigError):
        parse_key_script("t", key_interval_s=-1.0)


def test_key_names_and_aliases():
    assert action_for_key("W") is Action.FORWARD and action_for_key("d") is Action.RIGHT
    assert action_for_key(" ") is Action.UP and action_for_key("escape") is Action.QUIT
    assert canonical_key("\x1b") == "esc" and action_for_key("x") is None
