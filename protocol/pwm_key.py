"""The PWM authentication key on disk, and the counter a ground station must never reuse.

Both ends of an authenticated radio link (PROTOCOL.md §3, the ``'p'`` payload) are given the
same key file, ``--pwm-key FILE``: 64 hexadecimal characters (32 bytes), surrounding white space
ignored.  It is a secret, so :func:`read_pwm_key` refuses a file that anyone but its owner may
read or write (as OpenSSH refuses such a private key), anything that is not a regular file, and
anything that is not exactly a key, each with one line saying what to do.

The drone accepts a payload only if its counter is above the last one it accepted, so a ground
station that restarts must go on above every counter it has used; otherwise the still-flying
drone rejects each of its commands as a replay and its failsafe cuts the motors.  The counter
lives in a file beside the key (``FILE.counter``), written ahead of use in blocks
(:class:`CounterStore`): the file always holds a counter at least as high as any sent, a crash
at worst skips the unused rest of a block, and the control loop writes it once per block, not
once per command.
"""

from __future__ import annotations

import errno
import os
import stat
import string
from pathlib import Path

from protocol.errors import ConfigError
from protocol.pwm import COUNTER_MAX, KEY_LEN, PwmSigner

#: Permission bits a key file must not have: any access for the group or for others.
TOO_OPEN = 0o077
#: A key file is one line; anything longer is not a key file (and is not read whole).
MAX_KEY_FILE_BYTES = 4096
#: Counters reserved per write of the counter file: 10 000 commands, 100 s at 100 Hz.
COUNTER_BLOCK = 10_000
_HEX = frozenset(string.hexdigits)


def read_pwm_key(path: str | os.PathLike) -> bytes:
    """The 32-byte key in ``path``.

    Raises
    ------
    ConfigError
        The file is missing or unreadable, not a regular file, readable or writable by the
        group or others, or not 64 hexadecimal characters.
    """
    source = os.fspath(path)
    try:
        # O_NONBLOCK: opening a FIFO by mistake must not hang; it is refused just below
        fd = os.open(source, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        why = "no such file" if exc.errno == errno.ENOENT else exc.strerror or str(exc)
        raise ConfigError(f"cannot read the PWM key: {why}", source=source) from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)  # a folder cannot even be wrapped in a file object
        raise ConfigError("the PWM key is not a regular file", source=source)
    with os.fdopen(fd, "rb") as handle:
        mode = stat.S_IMODE(info.st_mode)
        if mode & TOO_OPEN:
            raise ConfigError(f"the PWM key is open to others (mode {mode:04o}); it must be "
                              f"readable by its owner only: chmod 600 {source}", source=source)
        data = handle.read(MAX_KEY_FILE_BYTES + 1)
    return parse_pwm_key(data, source=source)


def parse_pwm_key(data: bytes, *, source: str = "<key>") -> bytes:
    """The key that a key file's bytes hold (see :func:`read_pwm_key`)."""
    text = data.decode("ascii", "replace").strip() if len(data) <= MAX_KEY_FILE_BYTES else ""
    if len(text) != 2 * KEY_LEN or not _HEX.issuperset(text):
        raise ConfigError(f"a PWM key file holds {2 * KEY_LEN} hexadecimal characters "
                          f"({KEY_LEN} bytes), e.g. from: python -c \"import secrets; "
                          f"print(secrets.token_hex({KEY_LEN}))\"", source=source)
    return bytes.fromhex(text)


class CounterStore:
    """The highest counter a ground station may have signed with one key, in a file.

    Parameters
    ----------
    path : path
        The counter file: one decimal number (created, mode 0600, on the first reserve).
    block : int
        How many counters each write reserves.
    """

    def __init__(self, path: str | os.PathLike, *, block: int = COUNTER_BLOCK):
        if block < 1:
            raise ConfigError("a counter block holds at least one counter", source=str(path))
        self.path = Path(path)
        self.block = int(block)
        self.writes = 0

    @classmethod
    def beside(cls, key_path: str | os.PathLike, **kwargs) -> CounterStore:
        """The store of the key in ``key_path``: ``KEYFILE.counter``."""
        key_path = Path(key_path)
        return cls(key_path.with_name(key_path.name + ".counter"), **kwargs)

    def load(self) -> int:
        """The reserved counter on file (0: no file yet, the key is new).

        Raises
        ------
        ConfigError
            The file is unreadable or does not hold a counter: the counters already used are
            unknown, so the key cannot be used safely (delete the file only with a new key).
        """
        try:
            text = self.path.read_text(encoding="ascii").strip()
        except FileNotFoundError:
            return 0
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"cannot read the PWM counter ({exc.__class__.__name__}); the "
                              "counters already used are unknown", source=str(self.path)) from None
        if not (text.isascii() and text.isdigit()) or int(text) > COUNTER_MAX:
            raise ConfigError("the PWM counter file does not hold a counter; the counters "
                              "already used are unknown: use a new key (and delete this file)",
                              source=str(self.path))
        return int(text)

    def reserve(self, counter: int) -> int:
        """Make the file say that counters up to a block past ``counter`` may be in use, and
        return that high-water mark (the signer's next write is due after it).

        The new value is written to a temporary file, flushed to disk and renamed over the old
        one, so the file is never seen half written, even after a power cut.

        Raises
        ------
        ConfigError
            The file cannot be written.
        """
        reserved = min(int(counter) + self.block - 1, COUNTER_MAX)
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w", encoding="ascii") as handle:
                handle.write(f"{reserved}\n")
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, self.path)
        except OSError as exc:
            raise ConfigError(f"cannot write the PWM counter ({exc.strerror or exc})",
                              source=str(self.path)) from None
        self.writes += 1
        return reserved


def open_signer(key_path: str | os.PathLike, *, block: int = COUNTER_BLOCK) -> PwmSigner:
    """The ground station's signer for the key in ``key_path``, its counter continuing above
    every counter used with that key before (the file beside it), the first block reserved.

    Raises
    ------
    ConfigError
        The key file is refused (:func:`read_pwm_key`), the counter file is unreadable or
        cannot be written.
    """
    key = read_pwm_key(key_path)
    store = CounterStore.beside(key_path, block=block)
    last = store.load()
    signer = PwmSigner(key, last_counter=last, reserve=store.reserve)
    signer.reserve_ahead()
    return signer
