"""UDP endpoints written as MAVLink tools write them (MAVProxy, pymavlink): ``udpin:HOST:PORT``
listens on HOST:PORT, ``udpout:HOST:PORT`` sends to it from an ephemeral port; ``udp:`` is
``udpin:``.  One parser for the vehicle's and the ground station's ends."""

from __future__ import annotations

from protocol.errors import ConfigError


def parse_udp_url(url: str, *, key: str | None = None) -> tuple[str, str, int]:
    """``(mode, host, port)`` of a UDP endpoint URL, ``mode`` ``"udpin"`` or ``"udpout"``.

    Raises
    ------
    ConfigError
        Not of that form, or the port is not 0-65535 (1-65535 for ``udpout``, which sends
        there); ``key`` names the option it came from.
    """
    mode, _, rest = url.partition(":")
    host, _, port_text = rest.rpartition(":")
    mode = {"udp": "udpin"}.get(mode, mode)
    if mode not in ("udpin", "udpout") or not host or not port_text.isdigit():
        raise ConfigError(f"not a UDP endpoint (udpin:HOST:PORT or udpout:HOST:PORT): {url!r}",
                          key=key)
    port = int(port_text)
    if not (1 if mode == "udpout" else 0) <= port <= 65535:
        raise ConfigError(f"port out of range in {url!r}", key=key)
    return mode, host, port
