"""Reading robot files safely: regular files only, a hard byte limit, bounded includes.

A robot file (and every file its ``<include>`` elements pull in) is read only if it is a
regular file, and never beyond ``MAX_FILE_BYTES``: a FIFO, a device (``/dev/zero``) or a
huge file is refused with a message instead of blocking or filling the memory. MJCF
``<include>`` is inlined here, with MuJoCo's rules: the path is relative to the main
file's folder, the included file's root element is dropped (its children take the
include's place). Nesting is limited to ``MAX_INCLUDE_DEPTH`` levels (a cycle is named as
one), the number of included files to ``MAX_INCLUDES``; siblings do not count as depth.

`Stamp` records (path, size, mtime) of each file read, so that the robot cache can tell
when an included file changed.
"""

from __future__ import annotations

import os
import stat
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ModelError

__all__ = ["MAX_FILE_BYTES", "MAX_TOTAL_BYTES", "MAX_INCLUDE_DEPTH", "MAX_INCLUDES",
           "Stamp", "FileSet", "stamp", "read_bytes", "parse_file", "inline_includes"]

#: the largest robot file (and included file) read, in bytes (64 MiB)
MAX_FILE_BYTES = 64 * 1024 * 1024
#: the most bytes read for one robot, all its includes together (256 MiB)
MAX_TOTAL_BYTES = 256 * 1024 * 1024
#: nesting of <include> (an include inside an included file is depth 2)
MAX_INCLUDE_DEPTH = 20
#: included files of one robot, all levels together
MAX_INCLUDES = 1000


class XmlFileError(ModelError):
    """A robot file (or an included file) that cannot be read; a one-line reason."""


@dataclass(frozen=True)
class Stamp:
    path: str
    size: int
    mtime_ns: int


def stamp(path: Path) -> Stamp:
    st = path.stat()
    return Stamp(str(path), st.st_size, st.st_mtime_ns)


@dataclass
class FileSet:
    """The files read for one robot: their stamps and the bytes read so far."""

    stamps: list[Stamp] = field(default_factory=list)
    total: int = 0
    includes: int = 0


def read_bytes(path: Path, shown: str, files: FileSet) -> bytes:
    """The bytes of a regular file of at most MAX_FILE_BYTES; XmlFileError otherwise.

    ``shown`` is how the message names the file. The file is checked with ``stat`` before
    it is opened (opening a FIFO would block) and read with a limit (a file may grow).
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise XmlFileError(f"{shown} does not exist") from None
    except OSError as e:
        raise XmlFileError(f"cannot read {shown}: {e.strerror or e}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = ("a folder" if stat.S_ISDIR(st.st_mode) else
                "a FIFO" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise XmlFileError(f"{shown} is not a regular file ({kind})")
    if st.st_size > MAX_FILE_BYTES:
        raise XmlFileError(f"{shown} is {st.st_size} bytes, more than the limit of "
                           f"{MAX_FILE_BYTES} bytes for a robot file")
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise XmlFileError(f"cannot read {shown}: {e.strerror or e}") from None
    if len(data) > MAX_FILE_BYTES:
        raise XmlFileError(f"{shown} is more than the limit of {MAX_FILE_BYTES} bytes "
                           "for a robot file")
    files.total += len(data)
    if files.total > MAX_TOTAL_BYTES:
        raise XmlFileError(f"{shown}: the robot's files together are more than "
                           f"{MAX_TOTAL_BYTES} bytes")
    files.stamps.append(Stamp(str(path), st.st_size, st.st_mtime_ns))
    return data


def parse_file(path: Path, shown: str, files: FileSet) -> ET.Element:
    """The root element of an XML file read by `read_bytes`."""
    data = read_bytes(path, shown, files)
    if not data.strip():
        raise XmlFileError(f"{shown} is empty")
    try:
        return ET.fromstring(data)
    except ET.ParseError as e:
        raise XmlFileError(f"{shown} is not valid XML: {e}") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise XmlFileError(f"cannot read {shown}: {e}") from None


def inline_includes(root: ET.Element, base_dir: Path, given: str, files: FileSet) -> None:
    """Replace every ``<include file=...>`` below ``root`` by the included file's
    children, recursively; iterative, so deep documents do not meet Python's recursion
    limit. Paths are relative to ``base_dir`` (the main file's folder, as MuJoCo)."""
    # stack of (element, chain of included files leading to it)
    stack: list[tuple[ET.Element, tuple[str, ...]]] = [(root, ())]
    while stack:
        elem, chain = stack.pop()
        # the chain of each child: an included child carries the files it came through
        items = [(c, chain) for c in elem]
        while any(c.tag == "include" for c, _ in items):
            new: list[tuple[ET.Element, tuple[str, ...]]] = []
            for child, ch in items:
                if child.tag == "include":
                    new.extend(_included(child, ch, base_dir, given, files))
                else:
                    new.append((child, ch))
            items = new
        if len(items) != len(elem) or any(a is not b for a, (b, _) in zip(elem, items,
                                                                          strict=False)):
            for c in list(elem):
                elem.remove(c)
            for c, _ in items:
                elem.append(c)
        stack.extend(items)


def _included(inc: ET.Element, chain: tuple[str, ...], base_dir: Path, given: str,
              files: FileSet) -> list[tuple[ET.Element, tuple[str, ...]]]:
    """The children of the file an <include> names, each with its chain of files."""
    fname = inc.get("file")
    if not fname:
        raise XmlFileError(f"robot file '{given}': <include> without a file attribute")
    inc_path = (base_dir / fname).resolve()
    if str(inc_path) in chain:
        raise XmlFileError(f"robot file '{given}': <include> cycle: "
                           + " -> ".join([*chain, str(inc_path)]))
    if len(chain) >= MAX_INCLUDE_DEPTH:
        raise XmlFileError(f"robot file '{given}': <include> nested more than "
                           f"{MAX_INCLUDE_DEPTH} levels deep")
    files.includes += 1
    if files.includes > MAX_INCLUDES:
        raise XmlFileError(f"robot file '{given}': more than {MAX_INCLUDES} included files")
    inc_root = parse_file(inc_path, f"included file '{fname}' of '{given}'", files)
    return [(sub, (*chain, str(inc_path))) for sub in list(inc_root)]
