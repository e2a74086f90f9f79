"""Reading the files a user hands in: checked before they are read, parsed strictly, never echoed.

Every file that a problem file names, and the problem file itself, goes through :func:`read_text`:

* it must be a regular file (a device such as ``/dev/zero``, a FIFO or a folder is refused before any
  byte is read) of at most :data:`MAX_FILE_BYTES`;
* a symlink loop, a missing file or a permission error gets one line that names the file;
* the text is UTF-8, with or without the byte-order mark that spreadsheets write; other bytes are
  refused with the byte offset;
* :func:`resolve_inside` keeps a path that a problem file names inside the problem file's folder
  (no absolute path, ``../`` or symlink out of it) unless the caller allows outside paths.

:func:`load_yaml` parses YAML with libyaml's safe loader when PyYAML has it (the pure-Python one
otherwise): no tags that build objects, duplicate keys refused with both lines, and integers too long to
convert named with their line. Messages quote at most :data:`SNIPPET_CHARS` characters of a file, marked
as a quote, and nothing of a file outside the problem's folder.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import yaml
from yaml.constructor import ConstructorError, SafeConstructor

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_PROBLEM_BYTES",
    "SNIPPET_CHARS",
    "load_yaml",
    "read_text",
    "resolve_inside",
    "snippet",
]

#: The largest file read (bytes): a path of 100,000 points is about 3 MB of CSV.
MAX_FILE_BYTES = 64 * 2**20
#: The largest problem file (bytes): 100,000 waypoints are about 3 MB of YAML, which libyaml parses in about
#: 3 s; a larger file is refused before it is parsed.
MAX_PROBLEM_BYTES = 8 * 2**20
#: The most characters of a file's content that a message quotes.
SNIPPET_CHARS = 40

_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def snippet(text: str) -> str:
    """A short quote of ``text`` for a message: at most :data:`SNIPPET_CHARS` characters, control characters
    escaped, cut with an ellipsis."""
    cut = text[:SNIPPET_CHARS]
    quoted = cut.encode("unicode_escape").decode("ascii")
    return repr(quoted + ("..." if len(text) > SNIPPET_CHARS else ""))


def resolve_inside(name: str, base: Path, *, key: str, where: str, allow_outside: bool = False) -> Path:
    """The file ``name`` (as a problem file's ``key`` gives it) relative to the folder ``base``, resolved through
    symlinks; ValueError if it leads outside ``base`` and ``allow_outside`` is false, or is a symlink loop."""
    base = Path(base).resolve()
    try:
        file = (base / name).resolve(strict=False)
    except (RuntimeError, OSError) as exc:  # Python < 3.13 raises RuntimeError for a loop
        raise ValueError(f"{where}: {key}: {name!r} is a symlink loop ({exc.__class__.__name__})") from None
    if not allow_outside and not file.is_relative_to(base):
        raise ValueError(
            f"{where}: {key}: {name!r} leads outside the problem file's folder {base}; move the file there, or "
            "pass --allow-outside-paths"
        )
    return file


def _check_file(path: Path, what: str, limit: int) -> int:
    """The size of the regular file ``path``; ValueError naming it if it is not one, is too large or unreadable."""
    try:
        st = os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ValueError(f"{path}: cannot read the {what} (a symlink loop)") from None
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "a device, FIFO or socket"
        raise ValueError(f"{path}: the {what} is {kind}, not a regular file; give a file")
    if st.st_size > limit:
        raise ValueError(f"{path}: the {what} has {st.st_size:,} bytes, more than the {limit // 2**20} MiB this reads")
    return st.st_size


def read_text(path: str | Path, what: str, limit: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (a leading byte-order mark dropped), checked before it is read
    (module docstring), of at most ``limit`` bytes. ``what`` names the file in messages ("problem file")."""
    path = Path(path)
    _check_file(path, what, limit)
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)  # a file that grew since the check is still read no further
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise ValueError(f"{path}: the {what} is larger than the {limit // 2**20} MiB this reads")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ValueError(f"{path}:{line}: the {what} is not UTF-8 text (byte {exc.start}); save it as UTF-8") from None


class _StrictLoader(_BaseLoader):  # type: ignore[misc, valid-type]
    """The safe loader, refusing duplicate keys and naming integers too long to convert."""


def _mapping(loader: SafeConstructor, node: yaml.MappingNode) -> dict:
    loader.flatten_mapping(node)
    seen: dict = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            first = seen.get(key)
        except TypeError:
            raise ConstructorError(None, None, "a key that is a list or a mapping", key_node.start_mark) from None
        if first is not None:
            raise ConstructorError(
                None, None, f"duplicate key {key!r} (first at line {first.line + 1})", key_node.start_mark
            )
        seen[key] = key_node.start_mark
    return loader.construct_mapping(node, deep=True)


def _integer(loader: SafeConstructor, node: yaml.ScalarNode) -> int:
    try:
        return loader.construct_yaml_int(node)
    except ValueError:
        raise ConstructorError(
            None, None, f"an integer of {len(node.value)} characters, too long to convert", node.start_mark
        ) from None


_StrictLoader.add_constructor("tag:yaml.org,2002:map", _mapping)
_StrictLoader.add_constructor("tag:yaml.org,2002:int", _integer)


def load_yaml(text: str, where: str):
    """The data of the YAML ``text`` (module docstring); ValueError ``where:line: ...`` on bad YAML."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a safe loader, with stricter mappings)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ValueError(f"{where}{line}: not valid YAML ({problem})") from None
