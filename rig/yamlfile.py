"""Reading YAML files people write: safely, with the line of every key, and errors that say
which file, line and key went wrong.

Only the safe subset of YAML is read (``yaml.SafeLoader``: no object construction). Duplicate
keys, which YAML silently resolves to the last one, are errors here.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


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


def load(path: str | Path, text: str | None = None) -> Document:
    """Parse a YAML file into plain data with line numbers. Raises :class:`FileError`."""
    path = str(path)
    if text is None:
        try:
            raw = Path(path).read_bytes()
        except OSError as exc:
            raise FileError(path, [(None, "", f"cannot read the file: {exc.strerror}")]) from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise FileError(path, [(None, "", f"not UTF-8 text ({exc.reason})")]) from None
    loader = None
    try:
        loader = yaml.SafeLoader(text)  # its reader rejects unprintable characters already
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
    doc.data = _build(node, (), doc, problems, constructor)
    if problems:
        raise FileError(path, problems)
    return doc


_PLAIN_TAGS = ("tag:yaml.org,2002:map", "tag:yaml.org,2002:seq")


def _build(node, loc, doc: Document, problems, constructor):
    doc.lines.setdefault(loc, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode | yaml.SequenceNode) and node.tag not in _PLAIN_TAGS:
        problems.append((node.start_mark.line + 1, key_path(loc),
                         f"not valid YAML here: the tag {node.tag} is not allowed (plain "
                         "mappings, lists and values only)"))
        return None
    if isinstance(node, yaml.MappingNode):
        out: dict = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                problems.append((key_node.start_mark.line + 1, key_path(loc),
                                 "keys must be plain words"))
                continue
            key = constructor.construct_object(key_node)
            key = str(key) if not isinstance(key, str) else key
            child = (*loc, key)
            if key in out:
                problems.append((key_node.start_mark.line + 1, key_path(child),
                                 "given twice (YAML would keep only the last)"))
                continue
            doc.lines[child] = key_node.start_mark.line + 1
            out[key] = _build(value_node, child, doc, problems, constructor)
            doc.lines[child] = key_node.start_mark.line + 1
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_build(v, (*loc, i), doc, problems, constructor) for i, v in enumerate(node.value)]
    try:
        return constructor.construct_object(node)
    except yaml.YAMLError as exc:
        problems.append((node.start_mark.line + 1, key_path(loc), f"cannot read value: {exc}"))
        return None
