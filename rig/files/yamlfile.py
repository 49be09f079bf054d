"""Reading YAML files people write: safely, with the line of every key, and errors that say
which file, line and key went wrong.

Only the safe subset of YAML is read (``yaml.SafeLoader``: no object construction). Duplicate
keys, which YAML silently resolves to the last one, are errors here. Nothing a file says can
make reading it expensive: only regular files of at most :data:`MAX_BYTES` are read; aliases
are expanded into at most :data:`MAX_VALUES` values and :data:`MAX_DEPTH` levels (a
"billion laughs" file or an alias that contains itself is refused, not expanded); merge keys
and tags are refused; a number too long or too large to read is an error at its line.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

#: The largest file read, bytes: protocol and rig files are a few kilobytes.
MAX_BYTES = 1 << 20
#: The most values (mappings, lists, scalars; aliases counted each time they are used).
MAX_VALUES = 100_000
#: The deepest nesting of mappings and lists.
MAX_DEPTH = 32
_MERGE_TAG = "tag:yaml.org,2002:merge"


class _TooBigError(Exception):
    def __init__(self, line: int | None, key: str, message: str):
        self.problem = (line, key, message)


class FileError(ValueError):
    """A problem in a file people wrote, located by file, line and key.

    Attributes
    ----------
    path : the file
    problems : list of (line or None, key path, message)
    """

    def __init__(self, path: str | Path, problems: Iterable[tuple[int | None, str, str]]):
        self.path = str(path)
        self.problems = list(problems)
        super().__init__(self._text())

    def _text(self) -> str:
        lines = []
        for line, key, msg in self.problems:
            where = f"{self.path}:{line}" if line else self.path
            lines.append(f"{where}: {key}: {msg}" if key else f"{where}: {msg}")
        return "\n".join(lines)


@dataclass
class Document:
    """A YAML document: the plain data and the line of each key path."""

    path: str
    data: Any
    lines: dict[tuple, int] = field(default_factory=dict)
    text: str = ""

    def line_of(self, loc: tuple) -> int | None:
        """Line of the deepest known prefix of ``loc`` (1-based)."""
        loc = tuple(loc)
        while loc:
            if loc in self.lines:
                return self.lines[loc]
            loc = loc[:-1]
        return self.lines.get((), None)


def key_path(loc: Iterable) -> str:
    """``("steps", 2, "dwell", "frequency")`` -> ``steps[2].dwell.frequency``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
#: The most values (scalars, mappings, lists) a file may write out; a protocol has hundreds.
MAX_NODES = 20_000
_NODE_EVENTS = (yaml.ScalarEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent)


def _count_nodes(text: str, path: str) -> None:
    """Refuse a file of more than :data:`MAX_NODES` values while parsing, before any is
    composed: a 1 MiB file of 37,000 steps is refused in a fraction of a second."""
    n = 0
    for event in yaml.parse(text, Loader=_LOADER):
        if isinstance(event, _NODE_EVENTS):
            n += 1
            if n > MAX_NODES:
                raise FileError(path, [(event.start_mark.line + 1, "",
                                        f"more than {MAX_NODES} values: refused")])


def load(path: str | Path, text: str | None = None) -> Document:
    """Parse a YAML file into plain data with line numbers. Raises :class:`FileError`."""
    path = str(path)
    if text is None:
        raw = read_regular_file(path, MAX_BYTES, FileError)
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise FileError(path, [(None, "", f"not UTF-8 text ({exc.reason})")]) from None
    elif len(text) > MAX_BYTES:
        raise FileError(path, [(None, "", f"larger than {MAX_BYTES // 1024} KiB: refused")])
    loader = None
    try:
        # libyaml's parser where PyYAML has it (about 10 times faster: a 1 MiB file of 37k
        # steps is composed in about a second, not 11); either rejects unprintable characters
        _count_nodes(text, path)  # a file of too many values is refused before it is built
        loader = _LOADER(text)
        node = loader.get_single_node()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        msg = f"not valid YAML: {exc.problem or exc.context}"
        raise FileError(path, [(line, "", msg)]) from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        raise FileError(path, [(line, "", f"not valid YAML: {exc.reason} "
                                          f"(character {exc.character!r})")]) from None
    except (yaml.YAMLError, RecursionError) as exc:
        raise FileError(path, [(None, "", f"not valid YAML: {exc}")]) from None
    finally:
        if loader is not None:
            loader.dispose()
    doc = Document(path=path, data=None, text=text)
    if node is None:
        raise FileError(path, [(None, "", "the file is empty")])
    problems: list[tuple[int | None, str, str]] = []
    constructor = yaml.SafeLoader("")
    try:
        doc.data = _build(node, (), doc, problems, constructor, _Budget())
    except _TooBigError as exc:
        raise FileError(path, [exc.problem]) from None
    if problems:
        raise FileError(path, problems)
    return doc


def read_regular_file(path: str, limit: int, error=None) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes. A folder, a device, a pipe or a
    larger file is refused before anything is read: ``error(path, problems)`` is raised
    (:class:`FileError` by default)."""
    error = error or FileError
    try:
        st = os.stat(path)
    except OSError as exc:
        raise error(path, [(None, "", f"cannot read the file: {exc.strerror}")]) from None
    if not stat.S_ISREG(st.st_mode):
        what = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a device or a pipe)"
        raise error(path, [(None, "", f"{what}: refused")])
    if st.st_size > limit:
        raise error(path, [(None, "", f"larger than {limit // 1024} KiB: refused")])
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(path, [(None, "", f"cannot read the file: {exc.strerror}")]) from None
    if len(data) > limit:
        raise error(path, [(None, "", f"larger than {limit // 1024} KiB: refused")])
    return data


def read_text_file(path: str | Path, limit: int = MAX_BYTES) -> str:
    """The text (UTF-8) of a regular file of at most ``limit`` bytes, as
    :func:`read_regular_file` checks it; :class:`FileError` otherwise."""
    data = read_regular_file(str(path), limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileError(path, [(None, "", f"not UTF-8 text (byte {exc.start})")]) from None


class _Budget:
    def __init__(self) -> None:
        self.values = 0
        self.open: set[int] = set()  # the nodes being built: an alias to one is a cycle


_PLAIN_TAGS = ("tag:yaml.org,2002:map", "tag:yaml.org,2002:seq")


def _build(node, loc, doc: Document, problems, constructor, budget: _Budget):
    line = node.start_mark.line + 1
    budget.values += 1
    if budget.values > MAX_VALUES:
        raise _TooBigError(line, key_path(loc),
                           f"more than {MAX_VALUES} values (aliases expanded): refused")
    if len(loc) > MAX_DEPTH:
        raise _TooBigError(line, key_path(loc),
                           f"nested more than {MAX_DEPTH} levels deep: refused")
    doc.lines.setdefault(loc, line)
    if isinstance(node, yaml.MappingNode | yaml.SequenceNode):
        if node.tag not in _PLAIN_TAGS:
            problems.append((line, key_path(loc), f"not valid YAML here: the tag {node.tag} is "
                             "not allowed (plain mappings, lists and values only)"))
            return None
        if id(node) in budget.open:
            raise _TooBigError(line, key_path(loc), "an alias refers to a mapping or list "
                               "that contains it: refused")
        budget.open.add(id(node))
        try:
            if isinstance(node, yaml.MappingNode):
                return _mapping(node, loc, doc, problems, constructor, budget)
            return [_build(v, (*loc, i), doc, problems, constructor, budget)
                    for i, v in enumerate(node.value)]
        finally:
            budget.open.discard(id(node))
    try:
        return constructor.construct_object(node)
    except (yaml.YAMLError, ValueError, OverflowError) as exc:
        problems.append((line, key_path(loc), f"cannot read value: {_short(exc)}"))
        return None


def _mapping(node, loc, doc: Document, problems, constructor, budget: _Budget) -> dict:
    out: dict = {}
    for key_node, value_node in node.value:
        line = key_node.start_mark.line + 1
        if key_node.tag == _MERGE_TAG:
            problems.append((line, key_path(loc), "merge keys (<<) are not supported: write "
                             "the keys out"))
            continue
        if not isinstance(key_node, yaml.ScalarNode):
            problems.append((line, key_path(loc), "keys must be plain words"))
            continue
        try:
            key = constructor.construct_object(key_node)
        except (yaml.YAMLError, ValueError, OverflowError) as exc:
            problems.append((line, key_path(loc), f"cannot read key: {_short(exc)}"))
            continue
        key = str(key) if not isinstance(key, str) else key
        child = (*loc, key)
        if key in out:
            problems.append((line, key_path(child), "given twice (YAML would keep only the last)"))
            continue
        doc.lines[child] = line
        out[key] = _build(value_node, child, doc, problems, constructor, budget)
        doc.lines[child] = line
    return out


def _short(exc: Exception) -> str:
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if "digits" in text:  # Python's guard against huge integers
        return "a number with too many digits"
    return text[:200]
