"""Output names and folders: file names made from user text, checked before anything is computed.

A design's ``name`` (or any user text) becomes a file name only through :func:`safe_stem`: no
path separators, no ``..``, no control, format or bidirectional characters, at most
:data:`MAX_STEM` characters, so a file it names stays inside the folder the user chose
(:func:`inside` checks that too). Output folders and files are checked by :func:`output_dir`
and :func:`output_file` before a solve starts, so a read-only folder, a parent that is a file or
an output that names a folder is a one-line :class:`OutputPathError`, not a traceback after
minutes of computing. Imports nothing of magswim but :mod:`magswim.errors`.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import tempfile
import unicodedata
from pathlib import Path

from .errors import MagswimError, _quote

#: the most characters of a file-name stem made from user text (file systems allow 255 bytes
#: for a whole name; the stem leaves room for suffixes such as ``_5.2Hz.nc``)
MAX_STEM = 96

_UNSAFE = re.compile(r"[^\w.+-]+")  # keep letters, digits, _ . + - (Unicode letters included)
_RESERVED = {"con", "prn", "aux", "nul", *(f"com{i}" for i in range(10)), *(f"lpt{i}" for i in range(10))}


class OutputPathError(MagswimError, OSError):
    """An output folder or file cannot be written. The message names the option, the path and
    what is needed."""

    def __init__(self, option: str, path, allowed: str, reason: str = ""):
        self.option, self.path, self.allowed = option, path, allowed
        text = str(path)  # a path is quoted whole (up to the longest a file system takes)
        msg = f"{option}: must be {allowed}; instead received {repr(text) if len(text) <= 4096 else _quote(text)}"
        if reason:
            msg += f" ({reason})"
        super().__init__(msg)


def safe_stem(text: str, fallback: str = "design") -> str:
    """A file-name stem made from user text: NFKC-normalised; control, format and bidirectional
    characters removed; every run of other characters than letters, digits, ``_ . + -`` becomes
    ``_``; no leading dots or dashes; cut to :data:`MAX_STEM` characters (then ending in 8 hex
    digits of the text's hash, so that two long names stay apart); ``fallback`` when nothing is left.
    """
    text = unicodedata.normalize("NFKC", str(text)[:4096])
    text = "".join(ch for ch in text if unicodedata.category(ch)[0] != "C")  # Cc, Cf, Co, Cs, Cn
    stem = _UNSAFE.sub("_", text).strip("._-+ ")
    stem = re.sub(r"\.{2,}", ".", stem)
    if not stem:
        return fallback
    if stem.split(".")[0].lower() in _RESERVED:
        stem = "_" + stem
    if len(stem) > MAX_STEM:
        digest = hashlib.sha256(str(text).encode("utf-8", "replace")).hexdigest()[:8]
        stem = stem[: MAX_STEM - 9].rstrip("._-+") + "-" + digest
    return stem


def inside(folder: Path, name: str) -> Path:
    """``folder / name``, refused unless it lies directly inside ``folder`` (``name`` is a
    single file name, as :func:`safe_stem` makes)."""
    folder = Path(folder)
    path = folder / name
    if Path(name).name != name or path.resolve().parent != folder.resolve():
        raise OutputPathError("file name", name, f"a plain file name inside {folder}")
    return path


def _blocking_file(path: Path) -> Path | None:
    """The first existing ancestor of ``path`` (or ``path`` itself) that is not a folder."""
    for p in [path, *path.parents]:
        if p.exists():
            return None if p.is_dir() else p
    return None


#: the folders the checks created in this process, each made by that call (see
#: :func:`remove_created_if_empty`)
_CREATED: list[Path] = []


def _folder_problem(path: Path) -> str | None:
    """Why files cannot be written in the folder ``path`` (created if needed), or None."""
    block = _blocking_file(path)
    if block is not None:
        return f"{'it' if block == path else block} is a file, not a folder"
    try:
        missing = []
        for folder in (path, *path.parents):
            if folder.is_dir():
                break
            missing.append(folder)
        for folder in reversed(missing):  # outermost first; each one recorded as soon as made
            try:
                os.mkdir(folder)
            except FileExistsError:  # made meanwhile by someone else: theirs, not recorded
                continue
            _CREATED.append(folder)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".magswim-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return f"{path}: {exc.strerror or type(exc).__name__}"
    return None


def remove_created_if_empty() -> None:
    """Remove, deepest first, the folders that :func:`output_dir` and :func:`output_file` made in
    this process and that are still empty: a command that checked its output, then refused
    another input or failed, leaves nothing behind. Only folders those calls made themselves are
    touched, and only while empty (``rmdir``): a folder that existed, or holds anything, stays.
    (Another process that found such a folder already made, and has written nothing in it yet,
    would see it go: the window is the time between its check and its first file.)"""
    while _CREATED:
        with contextlib.suppress(OSError):  # not empty, or gone: left as it is
            os.rmdir(_CREATED.pop())


def forget_created() -> None:
    """Keep the folders made so far (a command that succeeded): a later failure in the same
    process (a notebook, a test runner) does not remove them."""
    _CREATED.clear()


def output_dir(path, option: str = "--out") -> Path:
    """Create the folder ``path`` (and its parents) if needed and check that files can be written in it."""
    path = Path(path)
    problem = _folder_problem(path)
    if problem:
        raise OutputPathError(option, path, "a folder that can be created or written", problem)
    return path


def output_file(path, option: str = "--out", *, folder_ok: bool = False) -> Path:
    """Check that the file ``path`` can be written (its folder is created if needed); with
    ``folder_ok`` (a Zarr store is a folder) an existing folder is accepted instead of a file."""
    path = Path(path)
    if path.name in ("", ".", ".."):
        raise OutputPathError(option, path, "a file name")
    if path.is_dir() and not folder_ok:
        raise OutputPathError(option, path, "a file name", "it names an existing folder")
    if folder_ok and path.exists() and not path.is_dir():
        raise OutputPathError(option, path, "a folder name (a Zarr store is a folder)", "it names an existing file")
    problem = _folder_problem(path.parent)
    if problem:
        raise OutputPathError(option, path, "a file in a folder that can be created or written",
                              problem.replace("it is a file", f"its folder {path.parent} is a file", 1))
    if path.is_file() and not os.access(path, os.W_OK):
        raise OutputPathError(option, path, "a file that can be replaced", "it is read-only")
    return path


__all__ = ["MAX_STEM", "OutputPathError", "inside", "output_dir", "output_file", "forget_created", "remove_created_if_empty", "safe_stem"]


@contextlib.contextmanager
def exclusive(out: Path, refuse):
    """Hold ``.<out>.lock`` (an advisory lock, where the OS has ``fcntl``) while a long run writes
    ``out``, so that a second run to the same path is refused instead of racing the first:
    ``refuse(who)`` gives the error to raise (``who``: the holder's process id, or "?")."""
    try:
        import fcntl
    except ImportError:  # no advisory locks here: go on unlocked
        yield
        return
    lock = out.with_name(f".{out.name}.lock")
    fh = open(lock, "a+")
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            raise refuse(fh.read().strip() or "?") from None
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        try:
            yield
        finally:
            lock.unlink(missing_ok=True)  # while still held: no lock file is left beside the output
    finally:
        fh.close()
