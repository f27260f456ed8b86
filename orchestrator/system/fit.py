"""Does a replacement FMU fit the place it was given for (``--fmu`` or the scenario's ``[fmus]``)?

Checked before the connections, so that an FMU given for the wrong component
(the observer as the plant) is reported as the user's choice of FMU, naming
the flag or table entry that chose it, and not as a connector to fix in the
``.ssd`` the user never touched.
"""
from __future__ import annotations

from ..errors import WiringError


def check_replacements(system, fmus: dict, origins: dict) -> None:
    """Every replaced component's FMU has the connectors the system wires to it, with their causality.

    A connector the ``.ssd`` declares but no connection uses may be missing (a third-party plant without
    ``alpha``): :func:`.wiring.check_connections` warns about it."""
    used = {(c.start_element, c.start_connector) for c in system.connections} | {
        (c.end_element, c.end_connector) for c in system.connections}
    for component, origin in origins.items():
        comp = system.components.get(component)
        if comp is None:
            continue
        fmu = fmus[component]
        native = _native_q_note(fmu, comp)  # also when it has every port a smaller q wires
        if native:
            raise WiringError(f"{origin}: {native}")
        missing = [c.name for c in comp.connectors.values() if c.name not in fmu.variables
                   and (component, c.name) in used]
        wrong = [f"{c.name} (an {fmu.variables[c.name].causality} there, the system needs an {c.kind})"
                 for c in comp.connectors.values() if c.name in fmu.variables and c.kind in ("input", "output")
                 and fmu.variables[c.name].causality != c.kind]
        if not missing and not wrong:
            continue
        problems = []
        if missing:
            problems.append(f"it has no port {', '.join(missing[:6])}{' ...' if len(missing) > 6 else ''}")
        if wrong:
            problems.append(", ".join(wrong[:4]))
        raise WiringError(
            f"{origin}: {fmu.path.name} (model {fmu.md.modelName!r}) does not fit component {component!r} of "
            f"{system.path.name}: {'; '.join(problems)} of the {len(comp.connectors)} connectors the system wires "
            f"to {component!r}; give an FMU made for that place (python -m orchestrator check-fmu CONTRACT FMU "
            "compares an FMU with one of ours)")


def _units_of(component) -> int | None:
    """q of the +SPEA a system component is wired for: 1 + the highest unit index j of its ``k_j``,
    ``k_hat_j`` or ``phi_d_j`` connectors (None when it has none)."""
    import re

    js = [int(m.group(1)) for name in component.connectors
          if (m := re.fullmatch(r"(?:k|k_hat|phi_d|phi|I)_(\d+)", name))]
    return max(js) + 1 if js else None


def _native_q_note(fmu, component) -> str:
    """For one of the project's native +SPEA FMUs, written for one q, in a system of another q: why it cannot fit."""
    from fmu_build.native import NATIVE_SPEA_UNITS

    cosim = getattr(fmu.md, "coSimulation", None)
    ident = getattr(cosim, "modelIdentifier", None)
    written_for, q = NATIVE_SPEA_UNITS.get(ident), _units_of(component)
    if written_for is None or q is None or q == written_for:
        return ""
    return (f"{fmu.path.name} ({ident}) is the native +SPEA {fmu.md.modelName} for q = {written_for} units only; "
            f"component {component.name!r} of this system is wired for q = {q}: run it with the Python "
            f"{fmu.md.modelName}.fmu built for q = {q} (python3 build_fmus.py --q {q})")


def suggest(name: str, candidates) -> str:
    """'; did you mean 'x'?' for the close matches of a misspelt name ('' if none)."""
    import difflib

    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.5)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
