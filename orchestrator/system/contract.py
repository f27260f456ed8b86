"""Interface contracts: does an FMU fit where one of ours sits (``python -m orchestrator check-fmu``)?

The contract of each of the project's FMUs is its block's port declaration
(:mod:`sftc_core.blocks`, documented in ``docs/reference/contract.md``). A replacement
FMU must provide every input and output of the contract with the same
causality and type, in a unit of the same quantity (another unit is converted on
the connection, an undeclared one is assumed; both are notes); it may add ports (inputs need a start value, which
FMI requires anyway) and may lack parameters (a scenario that sets a missing
parameter is refused by the master with the parameter's name). Differences that
change the co-simulation without breaking it -- direct feedthrough where the
contract has none, other start values or ranges -- are reported as notes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from sftc_core.blocks.registry import fmu_specs

from ..errors import FmuError
from ..engine.fmu import load_model_description
from ..engine.schedule import has_feedthrough
from .units import IncompatibleUnits, conversion, describe
from .wiring import _unit


@dataclass
class ContractReport:
    """Result of :func:`check_fmu`: ``problems`` break the contract, ``notes`` only inform."""

    contract: str
    path: Path
    problems: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def text(self) -> str:
        head = (f"{self.path}: meets the {self.contract} contract" if self.ok
                else f"{self.path}: does NOT meet the {self.contract} contract ({len(self.problems)} problem(s))")
        lines = [head] + [f"  problem: {p}" for p in self.problems] + [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


#: model names of the project's compiled plants and the contract each implements (plant_spea_c keeps
#: the model name plant_spea itself)
NATIVE_MODELS = {"plant_maccepa_c": "plant_maccepa"}


def components_by_contract(master) -> dict:
    """``{contract name: component}`` of a prepared master: each component under its FMU's model name,
    a compiled plant under the contract it implements (so its parameters are the plant's)."""
    by = {}
    for c in master.components:
        model = master.fmus[c].md.modelName
        by[NATIVE_MODELS.get(model, model)] = c
    return by


def contract_names() -> list:
    """Names of the FMUs that define a contract (the project's Python FMUs)."""
    return [s.name for s in fmu_specs()]


def _contract_block(name: str):
    for spec in fmu_specs():
        if spec.name == name:
            return spec.make_block()
    raise FmuError(f"no contract {name!r}; contracts are {', '.join(contract_names())} (see docs/reference/contract.md)")


def _same_number(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, bool) or isinstance(b, bool):  # a Boolean start is "true"/"false" in modelDescription.xml
        return str(a).lower() == str(b).lower()
    try:
        return abs(float(a) - float(b)) <= 1e-12 * max(1.0, abs(float(a)))
    except (TypeError, ValueError):
        return str(a) == str(b)


def _connected_ports(model: str) -> set:
    """Names of the ports of ``model`` that a connection of one of the project's systems uses."""
    from .systems import SYSTEMS

    names = set()
    for components, connections in SYSTEMS.values():
        for src, src_port, dst, dst_port in connections:
            names.update(p for c, p in ((src, src_port), (dst, dst_port)) if components.get(c) == model)
    return names


def _unit_note(report: ContractReport, where: str, v, md, contract_unit: str) -> None:
    """Units as the master treats them on a connection: undeclared is assumed, convertible is converted (notes);
    another quantity is a problem."""
    unit = _unit(v)
    if unit == contract_unit:
        return
    if not unit or not contract_unit:
        report.notes.append(f"{where} declares {'no unit' if not unit else repr(unit)}, the contract "
                            f"{repr(contract_unit) if contract_unit else 'none'}: the master assumes the unit of the "
                            "port at the other end of each connection (a warning at start-up)")
        return
    try:
        scale, offset = conversion(unit, md, contract_unit, None)
    except IncompatibleUnits as exc:
        report.problems.append(f"{where} has unit {unit!r}, the contract {contract_unit!r}: {exc}")
        return
    report.notes.append(f"{where} has unit {unit!r}, the contract {contract_unit!r}: the master converts on each "
                        f"connection ({describe(scale, offset)} into {contract_unit})")


def check_fmu(contract: str, path) -> ContractReport:
    """Compare the FMU at ``path`` with the contract of our FMU ``contract`` (e.g. ``plant_maccepa``)."""
    block = _contract_block(contract)
    path = Path(path)
    md = load_model_description(path, contract)
    report = ContractReport(contract, path)
    variables = {v.name: v for v in md.modelVariables}
    connected = _connected_ports(contract)
    for port in block.ports:
        v = variables.get(port.name)
        where = f"{port.causality} {port.name!r}"
        if v is None:
            unused = port.causality == "output" and port.name not in connected
            (report.problems if port.causality == "input" or not (unused or port.causality == "parameter")
             else report.notes).append(
                f"{where} [{port.unit or '1'}] is missing" + (
                    "; scenarios that set it will be refused" if port.causality == "parameter" else
                    "; the project's systems connect nothing to it (a warning at start-up; the results lack it)"
                    if unused else ""))
            continue
        if v.causality != port.causality:
            report.problems.append(f"{where} has causality {v.causality!r}")
            continue
        if v.type != port.type:
            report.problems.append(f"{where} has type {v.type}, the contract {port.type}")
        if port.type == "Real" and v.type == "Real":
            _unit_note(report, where, v, md, port.unit or "")
        if port.causality != "output" and not _same_number(v.start, port.start) and str(v.start) != str(port.start):
            report.notes.append(f"{where}: start value {v.start} differs from the contract's {port.start}")
        if port.type == "Real" and port.causality == "output":
            if not (_same_number(v.min, port.min) and _same_number(v.max, port.max)):
                report.notes.append(f"{where}: range [{v.min}, {v.max}] differs from the contract's [{port.min}, {port.max}] "
                                    "(the master stops a run when an output leaves its declared range)")
    declared = {p.name for p in block.ports}
    for v in md.modelVariables:
        if v.name not in declared and v.causality == "input" and v.start is None:
            report.problems.append(f"extra input {v.name!r} has no start value; it stays unconnected in our systems")
    feedthrough = has_feedthrough(md)
    if feedthrough and not block.direct_feedthrough:
        undeclared = any(u.dependencies is None for u in md.outputs)
        report.notes.append("its outputs depend directly on its inputs (the contract's do not"
                            + ("; it declares no dependencies, which FMI reads as every input" if undeclared else "")
                            + "): the Gauss-Seidel order puts it before the components it feeds, and where they "
                            "feed it back the master solves the loop by fixed-point iteration at every step "
                            "([feedthrough] <component> = false in a scenario skips that)")
    elif block.direct_feedthrough and not feedthrough:
        report.notes.append("its outputs do not depend on its inputs (the contract's do): under Gauss-Seidel its "
                            "outputs lag the contract's by one step")
    return report
