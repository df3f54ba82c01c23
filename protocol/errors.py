"""The error hierarchy shared by every quadstack package.

Errors are grouped by phase (decoding bytes, encoding values, reading configuration) and also
inherit the builtin a caller would naturally catch (``ValueError``), as python-can does.  Every
decoder in :mod:`protocol` raises only :class:`DecodeError` subclasses on bad input; the command
line turns any :class:`QuadstackError` into a one-line message and exit status 2.
"""

from __future__ import annotations


class QuadstackError(Exception):
    """Base of every error quadstack raises on purpose."""


class ProtocolError(QuadstackError):
    """Something on a wire or in a codec is wrong."""


class DecodeError(ProtocolError, ValueError):
    """Bytes that cannot be decoded into a message."""


class ChecksumError(DecodeError):
    """A CRC or authentication tag does not match."""


class TruncatedError(DecodeError):
    """Fewer (or more) bytes than the message needs."""


class UnknownTypeError(DecodeError):
    """A type byte or key that no message uses."""


class FieldRangeError(DecodeError):
    """A field decodes to a value outside its defined range."""


class EncodeError(ProtocolError, ValueError):
    """A value that cannot be encoded in the requested format."""


class ConfigError(QuadstackError, ValueError):
    """A configuration file or value (preset, course, key file) is unusable.

    Parameters
    ----------
    message : str
        What is wrong, in one line.
    source : str, optional
        The file (or other origin) the bad value came from.
    key : str, optional
        The dotted key inside that file.
    """

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None):
        self.message = message
        self.source = source
        self.key = key
        where = ": ".join(part for part in (source, key) if part)
        super().__init__(f"{where}: {message}" if where else message)


class PresetError(ConfigError):
    """A vehicle preset is missing, malformed or physically impossible."""
