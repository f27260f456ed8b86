"""Extracting an FMU or an SSP archive, with limits: what a ZIP file may put on the disk.

:func:`extract` checks every entry against the archive's central directory
before anything is written, and refuses

* an entry that would land outside the target folder (``../``, an absolute path);
* a symbolic link (an FMU has no use for one; followed, it reads or writes
  outside the folder);
* more than :data:`DEFAULT_LIMIT` (4 GiB) in all, or an entry of 1 MiB or more
  that expands more than :data:`DEFAULT_RATIO` (1000) times its compressed
  size: a "zip bomb". The declared sizes are the ones enforced, since Python's
  ``zipfile`` reads no more than an entry declares. A trusted archive past a
  limit is run by raising it: ``SFTC_EXTRACT_LIMIT`` (bytes, or with ``KiB``,
  ``MiB``, ``GiB``) and ``SFTC_EXTRACT_RATIO``.

An ``OSError`` while writing an entry (a 300-character name, a full disk)
becomes the caller's error type naming the archive and the entry; the
caller removes the half-extracted folder.
"""
from __future__ import annotations

import os
import stat
import zipfile
import zlib
from pathlib import Path

DEFAULT_LIMIT = 4 << 30
DEFAULT_RATIO = 1000
#: entries smaller than this are not checked for their ratio (a small text file of spaces compresses well too)
RATIO_FROM = 1 << 20
LIMIT_ENV, RATIO_ENV = "SFTC_EXTRACT_LIMIT", "SFTC_EXTRACT_RATIO"
_UNITS = {"kib": 1 << 10, "mib": 1 << 20, "gib": 1 << 30, "tib": 1 << 40, "b": 1}


def _size(text: str, error) -> int:
    raw = text.strip().lower().replace(" ", "")
    unit = next((u for u in _UNITS if raw.endswith(u) and raw[:-len(u)]), "")
    try:
        value = float(raw[:-len(unit)] if unit else raw) * _UNITS.get(unit, 1)
    except ValueError:
        value = -1.0
    if not value > 0 or value == float("inf"):
        raise error(f"{LIMIT_ENV}={text!r}: give the most an archive may extract to, in bytes or with KiB, MiB, "
                    "GiB (e.g. SFTC_EXTRACT_LIMIT=16GiB)")
    return int(value)


def limits(error) -> tuple:
    """``(bytes in all, ratio per entry)``: the defaults or the environment's ``SFTC_EXTRACT_LIMIT``/``_RATIO``."""
    limit = _size(os.environ[LIMIT_ENV], error) if os.environ.get(LIMIT_ENV) else DEFAULT_LIMIT
    ratio = DEFAULT_RATIO
    if os.environ.get(RATIO_ENV):
        try:
            ratio = float(os.environ[RATIO_ENV])
        except ValueError:
            ratio = -1.0
        if not ratio > 0:
            raise error(f"{RATIO_ENV}={os.environ[RATIO_ENV]!r}: give the largest expansion of one entry over its "
                        "compressed size, a number > 0 (e.g. SFTC_EXTRACT_RATIO=5000)")
    return limit, ratio


def _gib(n: float) -> str:
    for unit, size in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} bytes"


def check_entries(zf: zipfile.ZipFile, root: Path, where: str, error, kind: str = "FMU") -> None:
    """Refuse (``error(message)``) an entry outside ``root``, a symlink, or past the limits, before extracting."""
    limit, ratio = limits(error)
    total = 0
    for info in zf.infolist():
        dest = (root / info.filename).resolve()
        if dest != root and root not in dest.parents:
            raise error(f"{where} contains the entry {info.filename!r}, which points outside the extraction folder; "
                        f"refusing to extract this {kind}")
        if stat.S_ISLNK(info.external_attr >> 16):
            raise error(f"{where} contains the entry {info.filename!r}, a symbolic link; refusing to extract it "
                        "(an FMU or SSP archive holds files and folders only): rebuild the archive without links")
        total += info.file_size
        if total > limit:
            raise error(f"{where} expands to more than {_gib(limit)} (the extraction limit; at entry "
                        f"{info.filename!r}); if you trust the archive, raise the limit with the environment "
                        f"variable {LIMIT_ENV} (e.g. {LIMIT_ENV}=16GiB)")
        if info.file_size >= RATIO_FROM and info.file_size > ratio * max(info.compress_size, 1):
            raise error(f"{where}: the entry {info.filename!r} expands {info.file_size / max(info.compress_size, 1):.0f} "
                        f"times ({_gib(info.compress_size)} to {_gib(info.file_size)}), more than the limit of "
                        f"{ratio:g} for one entry (a zip bomb?); if you trust the archive, raise it with the "
                        f"environment variable {RATIO_ENV} (e.g. {RATIO_ENV}=100000)")


def extract(path: Path, root: Path, where: str, error, kind: str = "FMU") -> None:
    """Extract the ZIP archive ``path`` (an ``kind``: FMU or SSP archive) into the folder ``root`` after
    :func:`check_entries`; ``where`` starts the messages (names the archive), ``error`` is the exception type raised."""
    root = Path(root).resolve()
    try:
        with zipfile.ZipFile(path) as zf:
            check_entries(zf, root, where, error, kind)
            for info in zf.infolist():
                try:
                    zf.extract(info, root)
                except OSError as exc:
                    raise error(f"{where}: extracting the entry {info.filename!r} failed: {exc.strerror or exc}; "
                                "free space in the temporary folder (TMPDIR), or rebuild the archive with shorter "
                                "names") from None
                except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError) as exc:
                    raise error(f"{where}: the entry {info.filename!r} cannot be extracted ({exc}); the archive is "
                                "corrupt: rebuild or replace it") from None
    except zipfile.BadZipFile as exc:
        raise error(f"{where} is a corrupt ZIP archive: {exc}") from None
