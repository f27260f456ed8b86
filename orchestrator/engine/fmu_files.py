"""An FMU file before it is instantiated: its model description (checked, kept per file) and its extraction.

:func:`load_model_description` reads and checks ``modelDescription.xml`` (an FMI 2.0 or 3.0 co-simulation
FMU, no clocks); :func:`safe_extract` unpacks the archive within :mod:`.extract`'s limits; :class:`FmuCache`
keeps both for a process that runs many co-simulations (a campaign worker).
"""
from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path

from ..errors import FmuError
from . import fmi3
from .extract import extract


class FmuCache:
    """What runs in one process may share, kept by its owner (a campaign worker) and passed to each run's
    :class:`~orchestrator.engine.master.Master`: the parsed model description per FMU file and the
    extracted folder per (FMU file, component), both keyed by the file's path and modification time.

    Instances are never shared: every run instantiates fresh ones, so no state leaks from one run into
    the next. :meth:`release` removes the extracted folders (the owner calls it when it is done).
    """

    def __init__(self) -> None:
        self._descriptions = {}
        self._folders = {}

    @staticmethod
    def _key(path: Path) -> tuple:
        return str(path.resolve()), path.stat().st_mtime_ns

    def model_description(self, path, component: str):
        path = Path(path)
        if not path.is_file():
            return _read_model_description(path, component)  # the error naming the component and the fix
        key = self._key(path)
        if key not in self._descriptions:
            self._descriptions[key] = _read_model_description(path, component)
        return self._descriptions[key]

    def extracted(self, path: Path, component: str) -> Path:
        key = (*self._key(path), component)
        folder = self._folders.get(key)
        if folder is None or not folder.is_dir():
            folder = self._folders[key] = safe_extract(path, component)
        return folder

    def holds(self, folder: Path) -> bool:
        """Is ``folder`` one of the kept extractions (so a run's close must leave it)?"""
        return folder in self._folders.values()

    def release(self) -> None:
        """Forget the kept model descriptions and remove the kept extracted folders."""
        for folder in self._folders.values():
            shutil.rmtree(folder, ignore_errors=True)
        self._folders.clear()
        self._descriptions.clear()


def load_model_description(path: Path, component: str, cache: FmuCache | None = None):
    """fmpy's model description of ``path`` (kept in ``cache`` if given), or :class:`FmuError` naming the
    component and the fix."""
    if cache is not None:
        return cache.model_description(path, component)
    return _read_model_description(Path(path), component)


def _read_model_description(path: Path, component: str):
    from fmpy import read_model_description

    if not path.is_file():
        hint = " (build the project's FMUs with `python build_fmus.py`)" if "build" in path.parts else ""
        raise FmuError(f"component {component!r}: FMU file {path} not found{hint}")
    if not zipfile.is_zipfile(path):
        raise FmuError(f"component {component!r}: {path} is not an FMU (not a ZIP archive); rebuild or replace it")
    try:
        md = read_model_description(str(path), validate=True)
    except Exception as exc:
        raise FmuError(f"component {component!r}: {path} has no valid modelDescription.xml: {exc}") from None
    if fmi3.is_fmi3(md):
        fmi3.refuse_clocks(md, path, component)
    if md.fmiVersion not in ("2.0", "3.0") or md.coSimulation is None:
        raise FmuError(f"component {component!r}: {path} is not an FMI 2.0 or 3.0 co-simulation FMU "
                       f"(fmiVersion {md.fmiVersion}, co-simulation {'yes' if md.coSimulation else 'no'})")
    return fmi3.scalar_view(md) if fmi3.is_fmi3(md) else md


def safe_extract(path: Path, component: str) -> Path:
    """Extract an FMU to a new temporary folder within the limits of :mod:`.extract` (nothing outside it, no
    symlink, no zip bomb); on any error the folder is removed and :class:`FmuError` names the FMU and the entry."""
    target = Path(tempfile.mkdtemp(prefix=f"sftc_{component}_"))
    try:
        extract(path, target, f"component {component!r}: {path}", FmuError)
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise
    return target
