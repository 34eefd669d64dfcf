"""The app's data folder: the only place it writes to and serves files from.

Layout (each made when first needed)::

    DATA/designs/   designs saved from the studio (TOML)
    DATA/exports/   downloads made on request: design TOML, result netCDF and CSV, figure PNGs
    DATA/sweeps/    sweeps run from the studio (netCDF, with their .partial/ while they run)
    DATA/sessions/  the operator console's session logs

Every name that comes from the browser passes :func:`magswim.outpaths.safe_stem` and
:func:`magswim.outpaths.inside`; a download is served only when its path, resolved (links
followed), is a regular file inside one of these folders with one of :data:`SUFFIXES`.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

from ..errors import MagswimError
from ..outpaths import inside, output_dir, safe_stem
from . import limits as L

FOLDERS = ("designs", "exports", "sweeps", "sessions")
#: what a download may be
SUFFIXES = {".toml": "application/toml", ".nc": "application/x-netcdf", ".csv": "text/csv",
            ".png": "image/png", ".jsonl": "application/jsonl", ".json": "application/json"}


def download_stem(text: str) -> str:
    """:func:`~magswim.outpaths.safe_stem` of ``text``, with no run of separators (a name ending
    in ``_`` joined to ``_4Hz``, or ``a /_b``, would make a double underscore in the file name)."""
    stem = re.sub(r"[_+-]*_[_+-]*", "_", safe_stem(text))
    stem = re.sub(r"-{2,}", "-", stem).strip("._-+ ")
    return stem or "design"


class FileRefused(MagswimError, ValueError):
    """A file name or path from the browser that the data folder does not serve or take."""


class NotServed(FileRefused):
    """A ``/files/<folder>/<name>`` path that names no file the data folder serves (HTTP 404)."""


class DataFolder:
    def __init__(self, root: str | Path):
        self.root = output_dir(Path(root), "--data").resolve()

    def folder(self, name: str) -> Path:
        if name not in FOLDERS:
            raise FileRefused(f"folder: must be one of {', '.join(FOLDERS)}; instead received {str(name)[:60]!r}")
        return output_dir(self.root / name, "--data")

    def path(self, folder: str, stem: str, suffix: str) -> Path:
        """``DATA/folder/<safe stem><suffix>``: a file name made from user text, kept inside."""
        return inside(self.folder(folder), download_stem(stem) + suffix)

    def write_text(self, path: Path, text: str) -> Path:
        """Write ``text`` to ``path`` atomically (a temporary file in the same folder, renamed)."""
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    def url(self, path: Path) -> str:
        rel = Path(path).resolve().relative_to(self.root)
        return "/files/" + rel.as_posix()

    def resolve_download(self, rel: str) -> Path:
        """The file a ``/files/<rel>`` URL names, or :class:`NotServed`: the path must be
        ``<folder>/<name>`` with a known folder and suffix, and resolve to a regular file there."""
        if not isinstance(rel, str) or len(rel) > 300 or "\x00" in rel or "\\" in rel:
            raise NotServed("file: not a file of the data folder")
        parts = rel.split("/")
        if len(parts) != 2 or parts[0] not in FOLDERS or parts[1] in ("", ".", "..") or parts[1].startswith("."):
            raise NotServed("file: not a file of the data folder")
        folder = (self.root / parts[0]).resolve()
        path = (folder / parts[1]).resolve()
        if path.parent != folder or folder.parent != self.root or path.suffix.lower() not in SUFFIXES:
            raise NotServed("file: not a file of the data folder")
        if not path.is_file():
            raise NotServed("file: no such file in the data folder")
        return path

    def listing(self, folder: str, suffix: str) -> list[dict]:
        """The files of ``DATA/folder`` ending in ``suffix``, newest first (at most
        :data:`~magswim.web.limits.MAX_LISTED_FILES`)."""
        base = self.folder(folder)
        items = []
        with os.scandir(base) as it:
            for entry in it:
                if entry.name.startswith(".") or not entry.name.endswith(suffix) or not entry.is_file(follow_symlinks=False):
                    continue
                st = entry.stat(follow_symlinks=False)
                items.append({"name": entry.name, "stem": entry.name[: -len(suffix)], "bytes": st.st_size,
                              "modified": st.st_mtime, "url": f"/files/{folder}/{entry.name}"})
                if len(items) >= 10 * L.MAX_LISTED_FILES:
                    break
        items.sort(key=lambda d: -d["modified"])
        return items[: L.MAX_LISTED_FILES]
