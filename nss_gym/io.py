"""Files the package writes: to a temporary name beside the target, then renamed, so a reader never sees half."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

#: What a temporary file of :func:`atomic_path` ends with: such a file is a write cut short, never a result.
TMP_SUFFIX = ".tmp"


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` to write to; on leaving the block without an exception it is
    flushed to disk and renamed onto ``path`` (``os.replace``), so ``path`` is either the old file or the whole
    new one. On an exception the temporary file is removed and ``path`` is untouched."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    os.close(fd)
    try:
        os.chmod(tmp, _file_mode(path))  # mkstemp's 0600 would make the result private
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def is_temporary(path) -> bool:
    """Whether ``path`` is a temporary file of :func:`atomic_path` (``.NAME.xxxx.tmp``): a write a kill cut short."""
    name = Path(path).name
    return name.startswith(".") and TMP_SUFFIX in name


def remove_temporaries(folder, *, recursive: bool = False) -> list[Path]:
    """Delete the temporary files a killed write left in ``folder`` (and below it, ``recursive``); their paths."""
    found = [p for p in (Path(folder).rglob if recursive else Path(folder).glob)(f".*{TMP_SUFFIX}*") if p.is_file()]
    for p in found:
        p.unlink()
    return found


def check_output_folder(folder, flag: str) -> None:
    """Before any work: ``folder`` (given as ``flag``) is a folder, or can be made as one, where this process may
    write; ValueError in one line otherwise. It need not exist: its nearest existing ancestor is checked."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{flag} {folder} is a file, not a folder")
    probe = folder
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {folder}: {probe} is not a writable folder")


def check_output_file(path, flag: str) -> None:
    """Before any work: ``path`` (given as ``flag``) is a file path that can be written -- not a folder, in a folder
    this process may write (or make); ValueError in one line otherwise."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{flag} {path} is a folder: give the path of a file (say {path / 'results.json'})")
    check_output_folder(path.parent, f"{flag}'s folder")


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (a temporary file in the same folder, then ``os.replace``)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (a temporary file in the same folder, then ``os.replace``)."""
    return write_bytes(path, text.encode())


def _file_mode(path: Path) -> int:
    """The mode of the file it replaces, or what a plain ``open(path, "w")`` would give (0666 less the umask)."""
    try:
        return path.stat().st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def write_json(path, obj) -> Path:
    """``obj`` as indented JSON at ``path``, atomically (floats from numpy are written as floats)."""
    return write_text(path, json.dumps(obj, indent=2, default=float) + "\n")
