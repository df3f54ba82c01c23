"""CAN log files read with python-can's readers, chosen by suffix, surviving bad records.

``.asc .blf .csv .log .trc``, each optionally ``.gz``: :data:`LOG_FORMATS` maps a suffix to
python-can's reader for it.  python-can's readers are generators that stop at the first record
they cannot parse; a log with one garbled line would lose everything after it.  So:

* text formats are fed through a line counter; when the reader raises on a record, that record
  is counted (:attr:`CanLogReader.bad_records`, the first one's line number kept) and a fresh
  reader resumes on the next line, primed with the file's header lines (the lines before the
  first frame) replayed, so that it parses the rest exactly as the first would have.  Lines the
  reader passes over without a frame (headers, comments, unrecognised text) are counted as
  :attr:`~CanLogReader.lines_ignored`;
* binary BLF cannot be resynchronised: a corrupt object ends the log.  A short read (the file
  cut off, within an object or before the size its header declares) is a truncation;
* a truncated or corrupt gzip stream ends the log like a truncated file.

In every case the frames before the damage are yielded and :attr:`~CanLogReader.error` says
what happened in one line.  A missing or unreadable file, or an unknown suffix, is a
:class:`~protocol.errors.ConfigError` at :meth:`CanLogReader.open`.
"""

from __future__ import annotations

import gzip
import io
import logging
import os
import zlib
from collections import deque
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import can

from protocol.errors import ConfigError

#: Header lines kept for restarting a text reader; a "header" longer than this is not one.
MAX_PROLOGUE_LINES = 200
TEXT_ENCODING = "utf-8"
#: The base header of a BLF object ("LOBJ", sizes, type).
_BLF_OBJECT_HEADER_SIZE = 16
_READ_CHUNK = 1024

# python-can's readers log a warning per line they skip (TRC); without a handler of the
# application's, Python's last-resort handler would print each to stderr.  The application's
# own logging configuration still receives them.
logging.getLogger("can").addHandler(logging.NullHandler())


@dataclass(frozen=True)
class LogFormat:
    """One log format: the suffix, python-can's reader and how to open its file.

    Attributes
    ----------
    suffix : str
    reader : type
        A ``can.io.generic.MessageReader`` taking a file object.
    binary : bool
    kwargs : mapping
        Passed to the reader.
    """

    suffix: str
    reader: type
    binary: bool
    kwargs: Mapping[str, object] = field(default_factory=dict)


class BlfObjectReader(can.BLFReader):
    """python-can's BLF reader, refusing an object inside a container that claims to be shorter
    than its own base header: python-can's inner loop would stand on such an object for ever
    (an unknown header version skips by the object's size, here zero).  The objects before it
    are read; the log ends there with :class:`can.io.blf.BLFParseError`."""

    def _parse_data(self, data: bytes) -> Iterator[can.Message]:
        end = _first_undersized_object(data)
        if end is None:
            yield from super()._parse_data(data)
            return
        yield from super()._parse_data(data[:end])
        raise can.io.blf.BLFParseError(f"an object of under {_BLF_OBJECT_HEADER_SIZE} bytes")


def _first_undersized_object(data: bytes) -> int | None:
    """Where the chain of objects in a container's ``data`` meets one whose declared size is
    under its base header's, walking it as python-can does; None if it never does."""
    pos = 0
    while pos + _BLF_OBJECT_HEADER_SIZE <= len(data):
        pos = data.find(b"LOBJ", pos, pos + 8)
        if pos < 0 or pos + _BLF_OBJECT_HEADER_SIZE > len(data):
            return None
        obj_size = int.from_bytes(data[pos + 8:pos + 12], "little")
        if obj_size < _BLF_OBJECT_HEADER_SIZE:
            return pos
        pos += obj_size
    return None


#: Absolute ASC timestamps (from the header's date) like every other format's; python-can's
#: default is relative to the measurement start.
LOG_FORMATS: dict[str, LogFormat] = {
    f.suffix: f for f in (
        LogFormat(".asc", can.ASCReader, False, {"relative_timestamp": False}),
        LogFormat(".blf", BlfObjectReader, True),
        LogFormat(".csv", can.CSVReader, False),
        LogFormat(".log", can.CanutilsLogReader, False),
        LogFormat(".trc", can.TRCReader, False),
    )
}


def log_format_for(path: str | os.PathLike) -> tuple[LogFormat, bool]:
    """The format a file name means and whether it is gzip-compressed.

    Raises
    ------
    ConfigError
        An unknown suffix (one line naming the known ones).
    """
    suffixes = [s.lower() for s in Path(path).suffixes]
    gz = bool(suffixes) and suffixes[-1] == ".gz"
    suffix = (suffixes[-2] if len(suffixes) >= 2 else "") if gz else (suffixes[-1:] or [""])[0]
    fmt = LOG_FORMATS.get(suffix)
    if fmt is None:
        known = " ".join(LOG_FORMATS)
        raise ConfigError(f"unknown CAN log format {''.join(suffixes[-2:]) or '(no suffix)'}"
                          f" (known: {known}, each optionally .gz)", source=os.fspath(path))
    return fmt, gz


class CanLogReader:
    """The frames of one CAN log as ``can.Message`` (see the module docstring).

    Iterate it once; then read its counters and :attr:`error`.

    Attributes
    ----------
    frames : int
        Messages yielded (error frames included).
    bad_records : int
        Records the reader could not parse (text formats; each was skipped).
    first_bad_record : str or None
        Where the first was and why, e.g. ``line 57: invalid literal for int()``.
    lines_ignored : int or None
        Lines read that gave no frame, header included (text formats).
    error : str or None
        The log ended early or was damaged: one line (without the file name).
    """

    def __init__(self, path: Path, fmt: LogFormat, file: IO):
        self.path = path
        self.format = fmt
        self._file = file
        self.frames = 0
        self.bad_records = 0
        self.first_bad_record: str | None = None
        self.lines_ignored: int | None = None
        self.error: str | None = None
        self._binary: _CountingFile | None = None
        self._blf: can.BLFReader | None = None

    @classmethod
    def open(cls, path: str | os.PathLike) -> CanLogReader:
        """Open a log (its format by suffix).

        Raises
        ------
        ConfigError
            Unknown suffix, missing or unreadable file, not gzip when named ``.gz``, or (BLF)
            no BLF header.
        """
        path = Path(path)
        fmt, gz = log_format_for(path)
        file = _open(path, fmt, gz)
        reader = cls(path, fmt, file)
        if fmt.binary:
            reader._binary = _CountingFile(file)
            try:
                reader._blf = fmt.reader(reader._binary, **fmt.kwargs)
            except Exception as exc:  # struct.error, BLFParseError, EOFError, zlib.error...
                file.close()
                raise ConfigError(f"not a readable {fmt.suffix} log: {_describe(exc)}",
                                  source=str(path)) from None
        return reader

    def __iter__(self) -> Iterator[can.Message]:
        inner = self._iter_binary() if self.format.binary else self._iter_text()
        for message in inner:
            self.frames += 1
            yield message

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> CanLogReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _iter_text(self) -> Iterator[can.Message]:
        lines = _Lines(self._file)
        prologue: list[str] | None = None
        while True:
            lines.restart(prologue or ())
            reader = self.format.reader(lines, **self.format.kwargs)
            try:
                for message in reader:
                    if prologue is None:
                        prologue = lines.take_prologue()
                    yield message
                break
            except Exception as exc:  # python-can raises whatever its parsing hits
                if lines.io_error is not None:
                    break
                if lines.fresh == 0:  # the replayed header itself fails: nothing to resume
                    self.error = f"cannot parse the header again: {_describe(exc)}"
                    break
                self.bad_records += 1
                if self.first_bad_record is None:
                    self.first_bad_record = f"line {lines.line_no}: {_describe(exc)}"
                if prologue is None:
                    prologue = lines.take_prologue()
        if lines.io_error is not None:
            self.error = f"the file ends early at line {lines.line_no + 1} ({lines.io_error})"
        self.lines_ignored = max(0, lines.line_no - self.frames - self.bad_records)

    def _iter_binary(self) -> Iterator[can.Message]:
        counting = self._binary
        try:
            yield from self._blf
        except Exception as exc:  # BLFParseError, struct.error, zlib.error, EOFError
            if counting.short_read_at is None and not isinstance(exc, EOFError):
                self.error = f"corrupt at byte {counting.position}: {_describe(exc)}"
                return
            if counting.short_read_at is None:
                counting.short_read_at = counting.position
        declared = getattr(self._blf, "file_size", 0)
        if counting.short_read_at is not None:
            of = f" of the {declared} its header declares" if declared > counting.position else ""
            self.error = f"the file ends early: cut off at byte {counting.short_read_at}{of}"
        elif declared > counting.position:  # cut off between two objects
            self.error = (f"the file ends early: {counting.position} bytes of the {declared}"
                          " its header declares")


def _open(path: Path, fmt: LogFormat, gz: bool) -> IO:
    try:
        if path.is_dir():
            raise IsADirectoryError(21, "is a directory")
        if gz:
            raw = gzip.open(path, "rb")
            try:
                raw.peek(1)  # not gzip at all: fail here, as an unreadable file
            except (OSError, EOFError, zlib.error) as exc:
                raw.close()
                raise OSError(_describe(exc)) from None
            if fmt.binary:
                return raw
            return io.TextIOWrapper(raw, encoding=TEXT_ENCODING, errors="replace")
        if fmt.binary:
            return open(path, "rb")
        return open(path, encoding=TEXT_ENCODING, errors="replace")
    except (OSError, EOFError) as exc:
        reason = getattr(exc, "strerror", None) or _describe(exc)
        raise ConfigError(f"cannot read CAN log: {reason}", source=str(path)) from None


class _Lines:
    """A text file's lines for a python-can reader: counted, with replayed header lines first,
    and I/O errors (a cut-off gzip stream) turned into the end of the file."""

    def __init__(self, file: IO):
        self._file = file
        self._replay: deque[str] = deque()
        self._recorded: list[str] | None = []
        self.line_no = 0        # file lines consumed
        self.fresh = 0          # file lines consumed since the last restart
        self.io_error: str | None = None

    def restart(self, prologue) -> None:
        self._replay = deque(prologue)
        self.fresh = 0

    def take_prologue(self) -> list[str]:
        """The lines read so far but the last (the first frame's, or the first bad record's),
        and stop recording."""
        recorded, self._recorded = self._recorded or [], None
        return recorded[:-1]

    def __iter__(self) -> _Lines:
        return self

    def __next__(self) -> str:
        if self._replay:
            return self._replay.popleft()
        if self.io_error is not None:
            raise StopIteration
        try:
            line = next(self._file)
        except StopIteration:
            raise
        except (OSError, EOFError, ValueError, zlib.error) as exc:  # gzip cut off or corrupt
            self.io_error = _describe(exc)
            raise StopIteration from None
        self.line_no += 1
        self.fresh += 1
        if self._recorded is not None:
            self._recorded.append(line)
            if len(self._recorded) > MAX_PROLOGUE_LINES:
                self._recorded = None  # no header this long: restarts replay nothing
        return line

    def close(self) -> None:
        """python-can's readers close their file at the end; the log's owner does that."""


class _CountingFile:
    """A binary file for BLFReader that notices a short read (the file cut off).

    BLFReader reads an object's 16-byte base header, then the rest of the object and its
    padding; an empty read of a base header is the clean end of the file, any other read that
    returns less than it asked for is a cut.
    """

    def __init__(self, file: IO):
        self._file = file
        self.position = 0
        self.short_read_at: int | None = None
        self.gzip_cut = False

    def read(self, n: int = -1) -> bytes:
        # In chunks, so that a cut-off gzip stream (which raises EOFError rather than return
        # what it has) loses at most one chunk of the last object.
        chunks: list[bytes] = []
        wanted = n if n is not None and n >= 0 else 1 << 62
        got = 0
        while got < wanted:
            try:
                chunk = self._file.read(min(wanted - got, _READ_CHUNK))
            except EOFError:
                self.gzip_cut = True
                break
            if not chunk:
                break
            chunks.append(chunk)
            got += len(chunk)
        data = b"".join(chunks)
        self.position += got
        clean_end = got == 0 and n == _BLF_OBJECT_HEADER_SIZE and not self.gzip_cut
        if 0 <= got < wanted and n is not None and n >= 0 and not clean_end:
            if self.short_read_at is None:
                self.short_read_at = self.position
        return data

    def close(self) -> None:
        """BLFReader closes its file at the end; the log's owner does that."""


def _describe(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
