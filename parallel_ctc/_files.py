"""Files written by the package: refused when the target is a link or a special file, and written
whole or not at all (a temporary file beside the target, then renamed into place)."""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from .errors import InvalidInputError
from .validation import short_path


def check_target_file(path, what: str = "output file") -> Path:
    """``path`` as a Path if a regular file may be written there: refused (InvalidInputError) when it
    is a symbolic link (the write would land wherever the link points) or exists as anything but a
    regular file (a folder, a FIFO that would block the writer, a device)."""
    p = Path(path)
    try:
        st = os.lstat(p)
    except (FileNotFoundError, NotADirectoryError):  # nothing there yet (the folder check says the rest)
        return p
    except OSError as exc:
        raise InvalidInputError(f"{what} '{short_path(p)}' cannot be inspected: {exc.strerror}") from None
    if stat.S_ISLNK(st.st_mode):
        raise InvalidInputError(f"{what} '{short_path(p)}' is a symbolic link; give the path of a regular file "
                                "(a link is not written through)")
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode) else "a special file"
        raise InvalidInputError(f"{what} '{short_path(p)}' is {kind}, not a regular file; give a file name")
    return p


def check_target_folder(path, what: str = "--out", *, refuse_link: bool = False) -> Path:
    """``path`` as a Path if it is, or can become, a folder this process writes into: refused
    (InvalidInputError naming ``what``) when it exists and is not a folder or is not writable, when
    its nearest existing ancestor is a file or not writable, and with ``refuse_link`` when it is a
    symbolic link (a link is not written through)."""
    p = Path(path)
    shown = short_path(p)
    if refuse_link and p.is_symlink():
        raise InvalidInputError(f"{what} '{shown}' is a symbolic link; give a folder (a link is not written through)")
    if p.exists():
        if not p.is_dir():
            raise InvalidInputError(f"{what} '{shown}' exists and is not a folder; give a folder (it is created if missing)")
        if not os.access(p, os.W_OK | os.X_OK):
            raise InvalidInputError(f"{what} '{shown}' is not writable; give another folder")
        return p
    anc = p.absolute().parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise InvalidInputError(f"{what} '{shown}': '{short_path(anc)}' is a file, so no folder can be created under it")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise InvalidInputError(f"{what} '{shown}': cannot create it, '{short_path(anc)}' is not writable")
    return p


def _temporary_beside(p: Path) -> Path:
    """An empty temporary file in ``p``'s folder (created if missing), with the mode a file written
    by ``open()`` gets (0666 less the umask; mkstemp's 0600 would make a page unreadable to a web server)."""
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.stem}.", suffix=p.suffix or ".tmp", dir=p.parent)  # the suffix says the format
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    return Path(tmp)


def write_atomically(path, write, what: str = "output file") -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it into place
    (``os.replace``): ``path`` is always either the old file or the whole new one. The target is
    checked with :func:`check_target_file` first; returns it."""
    p = check_target_file(path, what)
    tmp = _temporary_beside(p)
    try:
        write(tmp)
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return p


def write_texts_atomically(files: list[tuple[Path, str]], what: str = "output file") -> None:
    """Write every (path, text) or none: each text goes to a temporary file in its target's folder
    (the same file system), and only when all are written are they renamed into place
    (``os.replace``); on any failure the temporary files are removed and the targets are left as
    they were. Targets are checked with :func:`check_target_file` first."""
    targets = [check_target_file(p, what) for p, _ in files]
    temps: list[Path] = []
    try:
        for p, (_, text) in zip(targets, files):
            temps.append(_temporary_beside(p))
            temps[-1].write_text(text, encoding="utf-8")
        for p, tmp in zip(targets, temps):
            os.replace(tmp, p)
    except BaseException:
        for tmp in temps:
            tmp.unlink(missing_ok=True)
        raise
