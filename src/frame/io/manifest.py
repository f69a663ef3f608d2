"""The manifest of a run folder: which files frame wrote there.

Every run folder carries ``manifest.json``, the relative paths of the files
and folders frame created in it. It is updated when the run starts, when a
simulation opens its trajectory, at every checkpoint, and when the run ends
(complete, failed or interrupted), so that even a run killed with SIGKILL
leaves a manifest of everything up to its last checkpoint.

``--overwrite`` (:func:`clear`) removes exactly the listed files, and only
when nothing else is in the folder: a folder with any other file (one frame
did not write, or one written after a kill and not yet recorded) is refused,
naming those files, and left untouched.

What a folder held before a ``--resume`` and was not frame's stays foreign:
:class:`Manifest` records it at the start and never claims it.

Example
-------
>>> import os, tempfile
>>> d = tempfile.mkdtemp()
>>> m = Manifest(d)
>>> open(os.path.join(d, "summary.json"), "w").write("{}")
2
>>> m.claim()
>>> open(os.path.join(d, "notes.txt"), "w").write("mine")
4
>>> foreign_files(d)
['notes.txt']
"""

from __future__ import annotations

import json
import os
import shutil

from ..errors import ValidationError

#: the manifest's file name inside a run folder
NAME = "manifest.json"
#: version of the manifest format
FORMAT = 1


def _walk(root: str) -> tuple[set, set]:
    """Relative paths of every file and every folder under ``root`` (links count as files)."""
    files = set()
    dirs = set()
    for here, subdirs, names in os.walk(root):
        rel = os.path.relpath(here, root)
        for d in list(subdirs):
            q = os.path.join(here, d)
            r = os.path.normpath(os.path.join(rel, d))
            if os.path.islink(q):
                files.add(r)
                subdirs.remove(d)
            else:
                dirs.add(r)
        for n in names:
            files.add(os.path.normpath(os.path.join(rel, n)))
    return files, dirs


def read(root: str) -> dict | None:
    """The manifest of ``root`` as ``{"files": [...], "dirs": [...]}``, or None if it has none
    (or an unreadable one, which counts as none: frame then claims nothing there)."""
    path = os.path.join(root, NAME)
    try:
        with open(path) as fh:
            doc = json.load(fh)
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("written_by") != "frame":
        return None
    files = doc.get("files")
    dirs = doc.get("dirs", [])
    if not isinstance(files, list) or not isinstance(dirs, list):
        return None
    return {"files": [str(f) for f in files], "dirs": [str(d) for d in dirs]}


def _write(root: str, files: set, dirs: set) -> None:
    doc = {"written_by": "frame", "format": FORMAT, "files": sorted(files | {NAME}), "dirs": sorted(dirs)}
    tmp = os.path.join(root, NAME + ".tmp")
    with open(tmp, "w") as fh:
        json.dump(doc, fh, indent=1)
    os.replace(tmp, os.path.join(root, NAME))


class Manifest:
    """The files frame writes in the run folder ``root`` in this process.

    Made when a run starts (after the folder was checked and cleared): what is
    in the folder then and is not in its manifest is foreign and never claimed.
    :meth:`claim` records everything else now present.
    """

    def __init__(self, root: str):
        self.root = root
        old = read(root) if os.path.isdir(root) else None
        self.files = set(old["files"]) if old else set()
        self.dirs = set(old["dirs"]) if old else set()
        present, present_dirs = _walk(root) if os.path.isdir(root) else (set(), set())
        self.foreign = (present - self.files - {NAME}) | (present_dirs - self.dirs)

    def claim(self, expected=()) -> None:
        """Record every file and folder now in the run folder that is not foreign, and the
        ``expected`` paths (files frame is about to write: listed before they exist, so a
        kill while writing them leaves nothing unlisted)."""
        if not os.path.isdir(self.root):
            return
        present, present_dirs = _walk(self.root)
        self.files |= {f for f in present if f not in self.foreign and not f.endswith(".tmp")}
        self.dirs |= {d for d in present_dirs if d not in self.foreign}
        for path in expected:
            rel = os.path.normpath(os.path.relpath(os.path.abspath(path), os.path.abspath(self.root)))
            if not rel.startswith(".."):
                self.files.add(rel)
                parent = os.path.dirname(rel)
                while parent:
                    self.dirs.add(parent)
                    parent = os.path.dirname(parent)
        try:
            _write(self.root, self.files, self.dirs)
        except OSError:
            pass  # a full disk: the run's own error reports it; the old manifest stays


def foreign_files(root: str) -> list:
    """Entries of ``root`` that its manifest does not list (all of them if it has none)."""
    doc = read(root)
    files, dirs = _walk(root)
    if doc is None:
        return sorted(files | dirs)
    known = set(doc["files"]) | {NAME}
    known_dirs = set(doc["dirs"])
    # a temporary file of a listed one (a write cut short by a kill) is frame's too
    foreign = {f for f in files if f not in known and not (f.endswith(".tmp") and f[:-4] in known)}
    # a folder frame did not list but that holds a listed file is frame's (a foreign file
    # inside it is named on its own); an unlisted folder with no listed file is foreign
    foreign |= {d for d in dirs - known_dirs if not any(f.startswith(d + os.sep) for f in known)}
    return sorted(foreign)


def check_clearable(root: str, shown: str | None = None) -> dict:
    """The manifest of ``root`` if :func:`clear` may empty it, else a ValidationError.

    Refuses a folder without a manifest (not a frame run, or a run by a frame
    older than the manifest) and a folder holding anything its manifest does
    not list, naming up to five of those entries."""
    shown = shown or root
    doc = read(root)
    if doc is None:
        raise ValidationError(
            f"--overwrite refused: {shown!r} has no manifest.json, so frame cannot tell which files it "
            f"wrote there (not a frame run, or one by an older frame); delete what you do not need by hand"
        )
    foreign = foreign_files(root)
    if foreign:
        more = f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""
        raise ValidationError(
            f"--overwrite refused: {shown!r} holds files frame did not write: "
            f"{', '.join(foreign[:5])}{more}; move them away or choose another --out"
        )
    return doc


def clear(root: str, shown: str | None = None) -> None:
    """Remove what frame wrote in ``root`` (``--overwrite``), or refuse before removing anything
    (see :func:`check_clearable`)."""
    doc = check_clearable(root, shown)
    for f in sorted(set(doc["files"]) | {NAME}):
        for q in (os.path.join(root, f), os.path.join(root, f) + ".tmp"):
            if os.path.islink(q) or os.path.isfile(q):
                os.remove(q)
            elif os.path.isdir(q):
                shutil.rmtree(q)
    for d in sorted(doc["dirs"], key=lambda s: -s.count(os.sep)):
        q = os.path.join(root, d)
        if os.path.isdir(q) and not os.path.islink(q):
            try:
                os.rmdir(q)
            except OSError:
                pass
