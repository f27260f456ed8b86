"""Run an SSP archive (``.ssp``) with the master: ``python -m orchestrator run FILE.ssp --out DIR``.

The archive is extracted to a temporary folder; its ``SystemStructure.ssd`` is
the system, the components' inline or ``.ssv`` parameter bindings are the
parameters, ``ssd:DefaultExperiment`` gives the start and stop time, the OSP
annotation ``osp:FixedStepAlgorithm baseStepSize`` the step and the
``org.sftc-cosim`` annotation the step order (Jacobi when absent: what other
SSP tools do). ``--stop-time``, ``--step``, ``--algorithm`` and ``--set``
override them as for a scenario file.
"""
from __future__ import annotations

import atexit
import math
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

from lxml import etree

from ..engine.extract import extract
from ..errors import ScenarioError
from .scenario import ALGORITHMS, ParameterValue, Scenario, parse_override
from .ssd import NS
from ..interop.ssp_export import OSP_NS, OSP_TYPE, SFTC_NS, SFTC_TYPE, SSD_NAME

_NS = dict(NS, osp=OSP_NS, sftc=SFTC_NS)
#: the temporary folder of every archive this process extracted -> the archive (for :func:`name_archive`)
_EXTRACTED = {}


def _extract(path: Path) -> Path:
    if not zipfile.is_zipfile(path):
        raise ScenarioError(f"{path}: not an SSP archive (not a ZIP file); export one with "
                            "`python -m orchestrator export-ssp SCENARIO --out FILE.ssp`")
    with zipfile.ZipFile(path) as zf:
        if SSD_NAME not in zf.namelist():
            raise ScenarioError(f"{path}: no {SSD_NAME} at the root of the archive; an .ssp holds its system there")
    target = Path(tempfile.mkdtemp(prefix="sftc_ssp_"))
    atexit.register(shutil.rmtree, target, True)
    try:
        extract(path, target, str(path), ScenarioError, "SSP archive")
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise
    _EXTRACTED[str(target.resolve())] = path
    return target.resolve()


def name_archive(exc: BaseException) -> None:
    """Reword ``exc``'s message so that a path inside an extracted archive names the ``.ssp`` and the entry
    (``model.ssp: SystemStructure.ssd: line 4: ...``), not the temporary folder (in place; never raises)."""
    if not _EXTRACTED or len(getattr(exc, "args", ())) != 1 or not isinstance(exc.args[0], str):
        return
    text = exc.args[0]
    for root, archive in _EXTRACTED.items():
        text = text.replace(root + os.sep, f"{archive}: ")
    exc.args = (text,)


def _seconds(where: str, name: str, raw: str, positive: bool = False) -> float:
    """The time attribute ``name="raw"`` in seconds, or :class:`ScenarioError` naming ``where`` and the fix."""
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or (positive and value <= 0):
        need = "a time in seconds > 0" if positive else "a finite time in seconds"
        raise ScenarioError(f"{where}: {name}={raw!r} is not {need}; fix the archive, or give "
                            f"{'--step' if name == 'baseStepSize' else '--stop-time'} on the command line")
    return value


def _typed_value(element, origin: str):
    kind = etree.QName(element).localname
    raw = element.get("value")
    try:
        if kind == "Real":
            return float(raw)
        if kind in ("Integer", "Enumeration"):
            return int(raw)
        if kind == "Boolean":
            if raw not in ("true", "false", "1", "0"):
                raise ValueError(raw)
            return raw in ("true", "1")
        if kind == "String":
            return raw if raw is not None else ""
    except (TypeError, ValueError):
        raise ScenarioError(f"{origin}: value {raw!r} is not a valid {kind}") from None
    raise ScenarioError(f"{origin}: parameters of type {kind} are not supported; use Real, Integer, Boolean or String")


def parameter_bindings(ssd_path: Path) -> dict:
    """``{component: {parameter: value}}`` from the components' first parameter binding (inline or ``.ssv``)."""
    tree = etree.parse(str(ssd_path))
    out = {}
    for comp in tree.getroot().findall("ssd:System/ssd:Elements/ssd:Component", NS):
        name = comp.get("name")
        binding = comp.find("ssd:ParameterBindings/ssd:ParameterBinding", NS)
        if binding is None:
            continue
        if binding.get("source"):
            root = ssd_path.parent.resolve()
            ssv = (root / binding.get("source")).resolve()
            where = f"{ssd_path}: line {binding.sourceline}: component {name!r} binds parameters from {binding.get('source')!r}"
            if root not in ssv.parents:  # refused before anything is read
                raise ScenarioError(f"{where}, which is outside the archive; an SSP archive's bindings name files "
                                    "inside it (e.g. resources/plant.ssv)")
            if not ssv.is_file():
                raise ScenarioError(f"{where}, which is not in the archive")
            try:
                pset = etree.parse(str(ssv)).getroot()
            except etree.XMLSyntaxError as exc:
                raise ScenarioError(f"{where}: {binding.get('source')}: line {exc.lineno}: not well-formed XML: "
                                    f"{exc.msg}; fix or re-export the archive") from None
        else:
            pset = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
        if pset is None:
            continue
        values = {}
        for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
            typed = next((ch for ch in p if isinstance(ch.tag, str)), None)
            origin = f"{ssd_path}: line {p.sourceline}: component {name!r} parameter {p.get('name')!r}"
            if typed is None:
                raise ScenarioError(f"{origin}: no value element (ssv:Real, ssv:Integer, ...)")
            values[p.get("name")] = ParameterValue(_typed_value(typed, origin), "", origin)
        out[name] = values
    return out


def load_ssp(path, overrides=(), stop_time=None, step=None, algorithm=None) -> Scenario:
    """A :class:`~orchestrator.system.scenario.Scenario` for the archive ``path`` (``overrides`` as ``--set``)."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: SSP archive not found")
    root_dir = _extract(path)
    ssd_path = root_dir / SSD_NAME
    try:
        root = etree.parse(str(ssd_path)).getroot()
    except etree.XMLSyntaxError as exc:
        raise ScenarioError(f"{path}: {SSD_NAME}: line {exc.lineno}: not well-formed XML: {exc.msg}") from None
    return scenario_of_ssd(root, ssd_path, path, f"SSP archive {path.name}", overrides, stop_time, step, algorithm)


def scenario_of_ssd(root, ssd_path: Path, path: Path, description: str, overrides=(), stop_time=None, step=None,
                    algorithm=None, default_times=None) -> Scenario:
    """The scenario of the parsed ``.ssd`` ``root`` (file ``ssd_path``, given as ``path``): its DefaultExperiment,
    step annotation and parameter bindings, then the command line's values. ``default_times`` (stop time, step):
    where neither gives them, those, said in a note (:func:`.single.default_time_note`)."""
    from .single import default_time_note

    sc = Scenario(path=path.resolve(), system=ssd_path, description=description, algorithm="jacobi")
    given = {"stop_time": stop_time is not None, "step": step is not None}
    exp = root.find("ssd:DefaultExperiment", NS)
    if exp is not None:
        where = f"{path}: {SSD_NAME}: line {exp.sourceline}: ssd:DefaultExperiment"
        sc.start_time = _seconds(where, "startTime", exp.get("startTime", "0"))
        if exp.get("stopTime") is not None:
            sc.stop_time = _seconds(where, "stopTime", exp.get("stopTime"))
            given["stop_time"] = True
        for ann in exp.findall("ssd:Annotations/ssc:Annotation", NS):
            if ann.get("type") == OSP_TYPE:
                fixed = ann.find("osp:Algorithm/osp:FixedStepAlgorithm", _NS)
                if fixed is not None and fixed.get("baseStepSize"):
                    sc.step = _seconds(f"{path}: {SSD_NAME}: line {fixed.sourceline}: osp:FixedStepAlgorithm",
                                       "baseStepSize", fixed.get("baseStepSize"), positive=True)
                    given["step"] = True
            elif ann.get("type") == SFTC_TYPE:
                ours = ann.find("sftc:Master", _NS)
                if ours is not None and ours.get("algorithm") in ALGORITHMS:
                    sc.algorithm = ours.get("algorithm")
    if default_times is not None:
        default_time_note(sc, given, default_times, f"{path} has no DefaultExperiment stopTime or OSP baseStepSize")
    sc.parameters = parameter_bindings(ssd_path)
    for text in overrides:
        component, name, value = parse_override(text)
        sc.parameters.setdefault(component, {})[name] = value
    if stop_time is not None:
        sc.stop_time = float(stop_time)
    if step is not None:
        sc.step = float(step)
    if algorithm is not None:
        sc.algorithm = algorithm
    if not sc.step > 0 or not math.isfinite(sc.stop_time):
        raise ScenarioError(f"{path}: a step of {sc.step} s up to {sc.stop_time} s cannot be run; give --step > 0 "
                            "and a finite --stop-time")
    ratio = (sc.stop_time - sc.start_time) / sc.step
    if sc.stop_time <= sc.start_time or abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
        raise ScenarioError(f"{path}: the run from {sc.start_time} s to {sc.stop_time} s is not a positive whole number "
                            f"of steps of {sc.step} s; set --stop-time or --step")
    return sc
