"""UDP endpoint URLs: one parser for the vehicle's end and the ground station's."""

import pytest

from protocol.errors import ConfigError
from protocol.udp_url import parse_udp_url


@pytest.mark.parametrize("url, expected", [
    ("udpin:0.0.0.0:14550", ("udpin", "0.0.0.0", 14550)),
    ("udp:127.0.0.1:14550", ("udpin", "127.0.0.1", 14550)),      # MAVProxy's spelling
    ("udpout:127.0.0.1:14550", ("udpout", "127.0.0.1", 14550)),
    ("udpin:127.0.0.1:0", ("udpin", "127.0.0.1", 0)),            # any free port
])
def test_endpoints_parse(url, expected):
    assert parse_udp_url(url) == expected


@pytest.mark.parametrize("url, match", [
    ("tcp:127.0.0.1:5760", "not a UDP endpoint"),
    ("udpout:127.0.0.1", "not a UDP endpoint"),
    ("udpout:127.0.0.1:0", "port out of range"),                 # nowhere to send to
    ("udpin:127.0.0.1:70000", "port out of range"),
])
def test_bad_endpoints_are_one_line_config_errors_naming_the_option(url, match):
    with pytest.raises(ConfigError, match=match) as err:
        parse_udp_url(url, key="--mavlink")
    assert str(err.value).startswith("--mavlink: ") and "\n" not in str(err.value)
