"""Trivial FMUs with the port counts of the project's FMUs, and systems of them.

For each FMU of a system, a pythonfmu script is generated with the same input
and output names (all Real, no units) and a ``do_step`` that does nothing; its
model description declares the same direct feedthrough, so the master steps
the trivial system in the same Gauss-Seidel order. Run through a master, such a
system measures the master's own overhead per macro step plus the cheapest
possible FMI round trips of a pythonfmu FMU with the binary our Python FMUs ship
(fmus/python_host/) -- what the benchmark compares
against libcosim on the very same FMUs.

The system is written as an SSP directory (``SystemStructure.ssd`` with the
FMUs in ``resources/``), zipped to ``.ssp`` for ``fmpy.ssp``, and a scenario
TOML for our master.
"""
from __future__ import annotations

import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_SCRIPT = '''"""Trivial FMU {model}: the ports of {model}, a doStep that does nothing (benchmark)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class {cls}(Fmi2Slave):
    author = "sftc-cosim benchmarks"
    description = "trivial FMU with the port counts of {model}"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in {inputs!r}:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        for name in {outputs!r}:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous))

    def do_step(self, current_time, step_size):
        return True

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {{}})
        inputs = [i for i, v in enumerate(root.find("ModelVariables"), start=1) if v.get("causality") == "input"]
        deps = " ".join(map(str, inputs)) if {feedthrough!r} else ""
        outputs = root.find("ModelStructure/Outputs")
        if outputs is not None:
            for unknown in outputs:
                unknown.set("dependencies", deps)
                if deps:
                    unknown.set("dependenciesKind", " ".join("dependent" for _ in inputs))
        return root
'''


def _ports(fmu_path: Path):
    from fmpy import read_model_description

    sys.path.insert(0, str(ROOT))
    from orchestrator.engine.schedule import has_feedthrough

    md = read_model_description(str(fmu_path))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    return inputs, outputs, has_feedthrough(md)


def build_trivial_system(system: str, fmu_dir: Path, out_dir: Path | None = None) -> dict:
    """Build the trivial twin of ``system`` ("maccepa" or "spea") from the FMUs in ``fmu_dir``.

    Returns ``{"dir", "ssd", "ssp", "scenario", "ports"}``: the SSP directory,
    its ``SystemStructure.ssd``, the zipped ``.ssp``, a scenario TOML for our
    master, and per component ``(n_inputs, n_outputs)``.
    """
    from pythonfmu.builder import FmuBuilder

    from fmu_build.native import find_compiler
    from fmu_build.python_host import host_binary, install
    from orchestrator.system.ssd_writer import write_ssd
    from orchestrator.system.systems import SYSTEMS

    components, connections = SYSTEMS[system]
    out = Path(out_dir or tempfile.mkdtemp(prefix=f"sftc_trivial_{system}_"))
    resources = out / "resources"
    resources.mkdir(parents=True, exist_ok=True)
    built = {}
    ports = {}
    for comp, model in components.items():
        inputs, outputs, feedthrough = _ports(Path(fmu_dir) / f"{model}.fmu")
        ports[comp] = (len(inputs), len(outputs))
        if model not in built:
            name = f"trivial_{model}"
            cls = "".join(part.title() for part in name.split("_"))
            with tempfile.TemporaryDirectory() as tmp:
                script = Path(tmp) / f"{name}.py"
                script.write_text(_SCRIPT.format(model=model, cls=cls, inputs=inputs, outputs=outputs,
                                                 feedthrough=feedthrough), encoding="utf-8")
                built[model] = Path(FmuBuilder.build_FMU(script, dest=resources))
                sys.modules.pop(name, None)
            install(built[model], host_binary(find_compiler()))  # the binary our Python FMUs ship
    ssd = write_ssd(out / "SystemStructure.ssd", f"trivial_{system}",
                    {c: built[m] for c, m in components.items()}, connections)
    ssp = out.with_suffix(".ssp")
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(ssd, "SystemStructure.ssd")
        for path in built.values():
            zf.write(path, f"resources/{path.name}")
    scenario = out / "trivial.toml"
    scenario.write_text(f'description = "trivial twin of the {system} system (benchmark)"\n'
                        f'system = "SystemStructure.ssd"\n\n[experiment]\nstop_time = 1.0\nstep = 0.001\n'
                        f'record = "all"\n', encoding="utf-8")
    return {"dir": out, "ssd": ssd, "ssp": ssp, "scenario": scenario, "ports": ports}
