"""Printing for a person, from every verb: a closed pipe or a dead terminal silences the
stream instead of ending the work (a log being written is never lost to a ``BrokenPipeError``).
Its own module so that a verb that prints does not load the run's machinery (``rig reanalyze``'s
client loaded numba for it)."""

from __future__ import annotations

import os


def say(text: str, stream) -> None:
    """Print for a person; a closed pipe or a dead terminal silences the stream for the rest of
    the process (it is pointed at the null device) instead of ending the run."""
    try:
        print(text, file=stream, flush=True)
    except (OSError, ValueError):  # BrokenPipeError, EIO after SIGHUP, a closed file
        silence(stream)


def silence(stream) -> None:
    try:
        fd = stream.fileno()
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, fd)
        os.close(null)
    except (OSError, ValueError):
        pass
