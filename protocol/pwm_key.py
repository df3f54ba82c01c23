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

The drone must remember too: a drone that forgot its last accepted counter when it rebooted
would take a replay of every command ever captured, for as long as the real ground station is
silent.  A real MCU keeps that counter in EEPROM; the emulated drone (``quadsim --pwm-key
FILE``) keeps it in ``FILE.accepted`` (:class:`AcceptedCounterStore`), with a fingerprint of the
key so that a new key starts afresh.  It is written once every ``block`` accepted commands, so
after a reboot a replay can reach at most the commands of the last block (one second at
100 Hz), and only until the real ground station's next command.
"""

from __future__ import annotations

import errno
import hashlib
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
#: Accepted commands per write of the drone's counter: one second at 100 Hz (an EEPROM cell
#: takes about 100 000 writes; spread over a kilobyte's records that is months of flight).
ACCEPTED_BLOCK = 100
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
        _replace_file(self.path, f"{reserved}\n", what="PWM counter", durable=True)
        self.writes += 1
        return reserved


class AcceptedCounterStore:
    """The drone's memory of the last PWM counter it accepted with one key, in a file.

    The file holds the key's fingerprint and a counter.  It is rewritten, by rename, when an
    accepted counter is ``block`` past the one on file; it is not flushed to disk, because it
    stands for the MCU's EEPROM, which the death of the drone's process (its power cut) must
    not lose, and a process's writes outlive it.

    Parameters
    ----------
    path : path
        The file (created, mode 0600, at the first write).
    key : bytes
        The key whose counters it keeps: a file of another key's is none of this one's.
    block : int
        Accepted commands per write.

    Attributes
    ----------
    writes, write_errors : int
        Writes done, and writes that failed (counted, never raised: the drone flies on).
    """

    def __init__(self, path: str | os.PathLike, key: bytes, *, block: int = ACCEPTED_BLOCK):
        if block < 1:
            raise ConfigError("a counter block holds at least one counter", source=str(path))
        self.path = Path(path)
        self.block = int(block)
        tagged = b"quadstack accepted pwm counter\0" + bytes(key)
        self.fingerprint = hashlib.sha256(tagged).hexdigest()[:16]
        self.written: int | None = None
        self.writes = self.write_errors = 0

    @classmethod
    def beside(cls, key_path: str | os.PathLike, key: bytes, **kwargs) -> AcceptedCounterStore:
        """The store of the key in ``key_path``: ``KEYFILE.accepted``."""
        key_path = Path(key_path)
        return cls(key_path.with_name(key_path.name + ".accepted"), key, **kwargs)

    def load(self) -> int | None:
        """The counter on file for this key, None when there is none (no file, another key's).

        Raises
        ------
        ConfigError
            The file is unreadable or damaged: which counters were accepted is unknown, and
            accepting any would open the drone to every captured command.
        """
        try:
            text = self.path.read_text(encoding="ascii")
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"cannot read the drone's PWM counter ({exc.__class__.__name__})",
                              source=str(self.path)) from None
        parts = text.split()
        if (len(parts) != 2 or not (parts[1].isascii() and parts[1].isdigit())
                or int(parts[1]) > COUNTER_MAX):
            raise ConfigError("the drone's PWM counter file is damaged, so the counters it "
                              "accepted are unknown: delete it only with a new key",
                              source=str(self.path))
        if parts[0] != self.fingerprint:
            return None
        self.written = int(parts[1])
        return self.written

    def remember(self, counter: int) -> None:
        """Note an accepted ``counter``; written when it is a block past the one on file."""
        if self.written is not None and counter < self.written + self.block:
            return
        try:
            _replace_file(self.path, f"{self.fingerprint} {int(counter)}\n",
                          what="drone's PWM counter", durable=False)
        except ConfigError:
            self.write_errors += 1
            return
        self.written = int(counter)
        self.writes += 1


def _replace_file(path: Path, text: str, *, what: str, durable: bool) -> None:
    """Write ``text`` to a temporary file beside ``path`` and rename it over ``path``, so the
    file is never seen half written; ``durable``: flushed to disk first (a power cut keeps it).

    Raises
    ------
    ConfigError
        The file cannot be written.
    """
    tmp = path.with_name(path.name + ".tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w", encoding="ascii") as handle:
            handle.write(text)
            if durable:
                handle.flush()
                os.fsync(handle.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        raise ConfigError(f"cannot write the {what} ({exc.strerror or exc})",
                          source=str(path)) from None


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
