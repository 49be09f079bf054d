"""Which revision of a rig file is current, and which one a protocol gets.

A rig file's revisions live side by side: ``NAME.yaml`` (the first, or whatever revision its
``revision`` key says), ``NAME.r2.yaml``, ``NAME.r3.yaml``, ... written by ``rig calibrate``
(:mod:`rig.files.revision`). Exactly one is *current*: the one a person accepted (``rig
calibrate ... --accept``, or ``rig accept NAME.rK.yaml`` after reading its changes). The
acceptance is the small YAML file ``NAME.current`` beside them::

    revision: 2
    file: NAME.r2.yaml
    accepted: 2026-12-22T09:00:00Z
    by: operator's name

Without it the base file ``NAME.yaml`` is current, as it always was. A protocol that names the
base file (``rig: NAME.yaml``) gets the current revision; one that names a revision
(``rig: NAME.r1.yaml``) is *pinned* to it, and ``rig check`` and ``rig run`` warn when that
revision is not the current one. A revision newer than the current one *waits*: it is used
by nothing until it is accepted, and ``rig check`` says so.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

_REVISION = re.compile(r"^(?P<stem>.+?)(\.r(?P<rev>[0-9]+))?$")
POINTER_SUFFIX = ".current"


@dataclass(frozen=True)
class Resolved:
    """The rig file a protocol gets."""

    path: Path  # the file read
    revision: int
    current: int  # the current revision of its family
    pinned: bool  # the protocol (or --rig) named this revision itself
    waiting: tuple[int, ...]  # revisions newer than the current one, not accepted

    def lines(self) -> list[str]:
        """What ``rig check`` and ``rig run`` say of it (warnings start with WARNING)."""
        out = [f"rig file {self.path} (revision {self.revision}"
               + (", current)" if self.revision == self.current else ")")]
        if self.revision != self.current:
            out.append(f"WARNING: revision {self.revision} is pinned; the current revision is "
                       f"{self.current}")
        if self.waiting:
            shown = ", ".join(str(r) for r in self.waiting)
            out.append(f"revision {shown} waits to be accepted (rig accept FILE, after reading "
                       "its changes): runs use revision "
                       f"{self.revision}")
        return out


def split(path: Path) -> tuple[str, int | None]:
    """(the family's stem, the revision the name gives or None): ``rig.r3.yaml`` ->
    ("rig", 3), ``rig.yaml`` -> ("rig", None)."""
    m = _REVISION.match(path.stem)
    return m["stem"], (int(m["rev"]) if m["rev"] else None)


def pointer(path: Path) -> Path:
    """The family's ``NAME.current`` file."""
    return path.with_name(split(path)[0] + POINTER_SUFFIX)


def family(path: Path) -> dict[int, Path]:
    """Every revision of ``path``'s family beside it, by revision number."""
    from rig.files.config import load_rig

    stem, _ = split(path)
    out: dict[int, Path] = {}
    base = path.with_name(stem + path.suffix)
    if base.is_file():
        out[int(load_rig(base)[0].revision)] = base
    for p in path.parent.glob(f"{stem}.r*{path.suffix}"):
        s, rev = split(p)
        if s == stem and rev is not None and p.is_file():
            out.setdefault(rev, p)
    return out


def current(path: Path) -> tuple[int, Path] | None:
    """(revision, file) the family's pointer names, or None without a pointer."""
    from rig.files.yamlfile import load

    ptr = pointer(path)
    if not ptr.is_file():
        return None
    doc = load(ptr)
    data = doc.data if isinstance(doc.data, dict) else {}
    rev, name = data.get("revision"), data.get("file")
    if type(rev) is not int or not isinstance(name, str):
        from rig.files.yamlfile import FileError

        raise FileError(str(ptr), [(1, "revision", "expected 'revision: N' and 'file: NAME'")])
    target = ptr.with_name(Path(name).name)
    if not target.is_file():
        from rig.files.yamlfile import FileError

        raise FileError(str(ptr), [(doc.line_of(("file",)), "file",
                                    f"{target} is not there: the current revision is missing")])
    return rev, target


def resolve(path: Path) -> Resolved:
    """The file a protocol naming ``path`` gets: the current revision for the base name, the
    named revision for a pinned one."""
    from rig.files.config import load_rig

    path = Path(path)
    _, named = split(path)
    ptr = current(path)
    revisions = family(path)
    if ptr is None:
        base = [r for r, p in revisions.items() if split(p)[1] is None]
        cur = base[0] if base else int(load_rig(path)[0].revision)
        cur_path = revisions.get(cur, path)
    else:
        cur, cur_path = ptr
    pinned = named is not None
    used = path if pinned else cur_path
    revision = int(load_rig(used)[0].revision)
    waiting = tuple(sorted(r for r in revisions if r > cur))
    return Resolved(used, revision, cur, pinned, waiting)


def accept(revision_file: Path, *, by: str = "", now: datetime | None = None) -> Path:
    """Make ``revision_file`` its family's current revision (the pointer written atomically:
    a reader sees the old one or the new one, never half of one). Returns the pointer."""
    from rig.files.config import load_rig

    revision_file = Path(revision_file)
    rev = int(load_rig(revision_file)[0].revision)
    when = (now or datetime.now(UTC)).strftime("%Y-%m-%dT%H:%M:%SZ")
    ptr = pointer(revision_file)
    text = (f"# the current revision of {split(revision_file)[0]}: what runs use\n"
            f"revision: {rev}\nfile: {revision_file.name}\naccepted: '{when}'\n"
            f"by: {by!r}\n")
    tmp = ptr.with_name(ptr.name + f".{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, ptr)
    return ptr
