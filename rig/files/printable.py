"""Text from files and logs made safe for a terminal.

A protocol's name, a prompt, a log's metadata or an event's message is text someone else
wrote. Printed raw, an escape sequence in it can move the cursor, erase lines or retitle the
window, and a carriage return or a newline can print a forged line (a ``completed`` over the
real outcome). :func:`printable` writes every control character (C0 but tab and newline, DEL,
C1) and the bidirectional overrides as a visible escape (``\\x1b``, ``\\u202e``);
``one_line=True`` escapes tab and newline too, for a name inside a line. :class:`SafeStream`
applies it to everything the command line prints (``rig.cli`` wraps stdout and stderr), and
:data:`Name` refuses control characters in the names of protocol and campaign files.
"""

from __future__ import annotations

import re

_UNSAFE = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")
_UNSAFE_LINE = re.compile("[\x00-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")


def _escape(m: re.Match) -> str:
    c = ord(m.group())
    return f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}"


def printable(text: object, *, one_line: bool = False) -> str:
    s = str(text)
    return (_UNSAFE_LINE if one_line else _UNSAFE).sub(_escape, s)


class SafeStream:
    """A text stream that escapes what :func:`printable` escapes (newlines kept); ``raw`` is
    the stream underneath, for a renderer that writes its own escape sequences (rich)."""

    def __init__(self, raw) -> None:
        self.raw = raw

    def write(self, text: str) -> int:
        self.raw.write(printable(text))
        return len(text)

    def __getattr__(self, name):  # flush, fileno, isatty, encoding, buffer, ...
        return getattr(self.raw, name)


def raw_stream(stream):
    """The stream under a :class:`SafeStream` (else ``stream`` itself)."""
    return getattr(stream, "raw", stream) if isinstance(stream, SafeStream) else stream


def no_control(value: str) -> str:
    """``value`` if it holds no control character (a name printed on terminals), else a
    ValueError saying where (``rig.files.schema.Name`` validates with it)."""
    m = _UNSAFE_LINE.search(value)
    if m:
        raise ValueError(f"control character {_escape(m)} at position {m.start()}: a name is "
                         "printed on terminals; use plain text")
    return value
