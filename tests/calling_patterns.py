"""Test helper: the calling patterns of other FMI hosts, on any of our FMUs (FMI 2.0 or 3.0, Python or native),
through fmpy (the master's :class:`FmuInstance`).

Every pattern returns the outputs it read, one row per communication point ``t_k = k h`` (the outputs got after
the inputs of ``t_k`` were set, before ``doStep(t_k, h)``), in the FMU's output order, Integer and Boolean
outputs as numbers. The patterns (issue 25):

* :func:`every_step`: every input set before every step (what our master does);
* :func:`held`: the inputs set once, then only doSteps (fmusim ``--start-value``, a constant block);
* :func:`only_changes`: an input set only when its value changes (Simulink, many test benches);
* :func:`get_after_set`: a set and get, another set and get at the same instant, the first values set back;
* :func:`state_restored`: the FMU state saved between two steps, the run continued, restored and run again;
* :func:`two_instances`: two instances of one FMU in one process, stepped in turn.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.engine.fmu import FmuInstance

H = 1e-3  # [s] the communication step of every FMU (DefaultExperiment)
#: Python FMU -> its native twin
TWINS = {"plant_maccepa": "plant_maccepa_c", "observer_maccepa": "observer_maccepa_c",
         "controller_maccepa": "controller_maccepa_c", "scenario_maccepa": "scenario_maccepa_c",
         "plant_spea": "plant_spea_c", "observer_spea_unit": "observer_spea_unit_c",
         "controller_spea": "controller_spea_c", "scenario_spea": "scenario_spea_c"}
#: the agreement rule of native and Python twins: 1e-9 relative, 1e-12 absolute floor (SI)
RTOL, ATOL = 1e-9, 1e-12


class Host:
    """One instance of an FMU, initialised with its default parameters, addressed by input/output position."""

    def __init__(self, path, name: str = "host") -> None:
        self.inst = FmuInstance(name, path)
        self.inst.instantiate()
        variables = self.inst.md.modelVariables
        self.input_names = [v.name for v in variables if v.causality == "input"]
        self.output_names = [v.name for v in variables if v.causality == "output"]
        self.inputs = [self.inst.batch("Real", [n]) for n in self.input_names]
        self.all_inputs = self.inst.batch("Real", self.input_names)
        kinds = {}
        for i, v in enumerate(v for v in variables if v.causality == "output"):
            kinds.setdefault(v.type, []).append(i)
        self.reads = [(self.inst.batch(kind, [self.output_names[i] for i in idx]), idx) for kind, idx in kinds.items()]
        self.inst.setup(0.0, None)
        self.inst.enter_initialization()
        self.inst.exit_initialization()

    @staticmethod
    def feedthrough(path) -> bool:
        """Does an output of the FMU at ``path`` depend on an input (a sampler: controller, observer)?"""
        from orchestrator.engine.fmu import load_model_description

        return any(u.dependencies for u in load_model_description(path, "host").outputs)

    def set(self, values, which=None) -> None:
        """Set every input to ``values`` (``which``: only the inputs at these positions)."""
        if which is None:
            self.all_inputs.values[:] = list(values)
            self.inst.set(self.all_inputs, 0.0)
            return
        for i in which:
            self.inputs[i].values[0] = values[i]
            self.inst.set(self.inputs[i], 0.0)

    def outputs(self) -> list:
        row = [0.0] * len(self.output_names)
        for batch, idx in self.reads:
            values = self.inst.get(batch, 0.0)
            for j, i in enumerate(idx):
                row[i] = float(values[j])
        return row

    def step(self, k: int) -> None:
        self.inst.do_step(k * H, H)

    def save(self):
        fmu = self.inst.fmu
        return fmu.getFMUState() if self.inst.fmi3 else fmu.getFMUstate()

    def restore(self, state) -> None:
        fmu = self.inst.fmu
        (fmu.setFMUState if self.inst.fmi3 else fmu.setFMUstate)(state)

    def close(self) -> None:
        self.inst.close()


def _run(path, pattern, *args):
    host = Host(path)
    try:
        return pattern(host, *args)
    finally:
        host.close()


def _step_rows(host, table, k0, k1, rows) -> None:
    for k in range(k0, k1):
        host.set(table[k])
        rows.append(host.outputs())
        if k + 1 < len(table):
            host.step(k)


def every_step(path_or_host, table) -> np.ndarray:
    """The inputs of row ``k`` of ``table`` set at ``t_k``, every step."""
    if not isinstance(path_or_host, Host):
        return _run(path_or_host, every_step, table)
    rows = []
    _step_rows(path_or_host, table, 0, len(table), rows)
    return np.array(rows)


def held(path_or_host, values, n: int) -> np.ndarray:
    """``values`` set once after initialisation, then ``n`` communication points with doSteps and no set."""
    if not isinstance(path_or_host, Host):
        return _run(path_or_host, held, values, n)
    host, rows = path_or_host, []
    host.set(values)
    for k in range(n):
        rows.append(host.outputs())
        if k + 1 < n:
            host.step(k)
    return np.array(rows)


def only_changes(path_or_host, table) -> np.ndarray:
    """An input set at ``t_k`` only if its value differs from the one set last (every input at ``t_0``)."""
    if not isinstance(path_or_host, Host):
        return _run(path_or_host, only_changes, table)
    host, rows, last = path_or_host, [], None
    for k, row in enumerate(table):
        changed = range(len(row)) if last is None else [i for i in range(len(row)) if row[i] != last[i]]
        host.set(row, changed)
        last = row
        rows.append(host.outputs())
        if k + 1 < len(table):
            host.step(k)
    return np.array(rows)


def get_after_set(path_or_host, table):
    """At every ``t_k``: set row k and get; set other values and get; set row k again and get; then step.

    Returns ``(rows, first)``: the outputs of the last get (the run's) and those of the first, which must be
    equal (a get evaluates from the committed state, nothing advances without a step)."""
    if not isinstance(path_or_host, Host):
        return _run(path_or_host, get_after_set, table)
    host, rows, first = path_or_host, [], []
    for k, row in enumerate(table):
        host.set(row)
        first.append(host.outputs())
        host.set([x * (1.0 + 1e-3) + 1e-4 for x in row])
        host.outputs()
        host.set(row)
        rows.append(host.outputs())
        if k + 1 < len(table):
            host.step(k)
    return np.array(rows), np.array(first)


def state_restored(path_or_host, table, saved_at: int):
    """The run of :func:`every_step` with the FMU state saved between the steps to and from ``t_saved_at``
    (before that instant's set); continued to the end, restored, run again from there.

    Returns ``(rows, again)``: the whole run's outputs and those of the continuation after the restore
    (the rows from ``saved_at`` on, which must equal the first continuation's)."""
    if not isinstance(path_or_host, Host):
        return _run(path_or_host, state_restored, table, saved_at)
    host, rows, again = path_or_host, [], []
    _step_rows(host, table, 0, saved_at, rows)
    state = host.save()
    _step_rows(host, table, saved_at, len(table), rows)
    host.restore(state)
    _step_rows(host, table, saved_at, len(table), again)
    return np.array(rows), np.array(again)


def two_instances(path, table, values):
    """Two instances of ``path`` in one process, stepped in turn: the first fed ``table`` every step, the second
    ``values`` held. Returns ``(table_rows, held_rows)``, which must equal those of one instance alone."""
    a, b = Host(path, "first"), Host(path, "second")
    try:
        rows_a, rows_b = [], []
        b.set(values)
        for k, row in enumerate(table):
            a.set(row)
            rows_a.append(a.outputs())
            rows_b.append(b.outputs())
            if k + 1 < len(table):
                a.step(k)
                b.step(k)
        return np.array(rows_a), np.array(rows_b)
    finally:
        a.close()
        b.close()


def agree(native, python) -> bool:
    """The twins' rule: every value within 1e-9 relative of the other, with an absolute floor of 1e-12."""
    return native.shape == python.shape and bool(np.allclose(native, python, rtol=RTOL, atol=ATOL, equal_nan=True))


def worst(native, python) -> str:
    """Where two output tables differ most (for a failure message)."""
    if native.shape != python.shape:
        return f"shapes {native.shape} and {python.shape}"
    excess = np.abs(native - python) - (ATOL + RTOL * np.abs(python))
    k, i = np.unravel_index(np.nanargmax(excess), excess.shape)
    return f"row {k} (t = {k * H:.3f} s), output {i}: {native[k, i]!r} vs {python[k, i]!r}"


# ---- the same patterns in the plain C host (tests/c_host/pattern_host.c) ---------------------------------
def _bits(x: float) -> str:
    import struct

    return struct.pack(">d", float(x)).hex()


def _unbits(text: str) -> float:
    import struct

    return struct.unpack(">d", bytes.fromhex(text))[0]


def host_script(md, unzipped, pattern: str, table, saved_at: int = 0, resources=None) -> str:
    """The script of ``pattern_host`` for the FMU of model description ``md`` extracted in ``unzipped``."""
    from orchestrator.engine import fmi3

    variables = md.modelVariables
    outputs = [v for v in variables if v.causality == "output"]
    by_type = {kind: [v.valueReference for v in outputs if v.type == kind] for kind in ("Real", "Integer", "Boolean")}
    token = md.instantiationToken if fmi3.is_fmi3(md) else md.guid
    folder = Path(unzipped) / "resources"
    where = resources or (str(folder) + "/" if fmi3.is_fmi3(md) else folder.as_uri())
    lines = [f"{pattern} {len(table)} {_bits(H)} {saved_at}", f"{token} {where}"]
    lines.append(" ".join(map(str, [len(table[0]) if len(table) else 0,
                                    *[v.valueReference for v in variables if v.causality == "input"]])))
    for kind in ("Real", "Integer", "Boolean"):
        lines.append(" ".join(map(str, [len(by_type[kind]), *by_type[kind]])))
    lines += [" ".join(_bits(x) for x in row) for row in table]
    return "\n".join(lines) + "\n"


def host_rows(md, stdout: str) -> np.ndarray:
    """The host's printed rows in the FMU's output order (the host prints Real, then Integer, then Boolean)."""
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    order = [i for kind in ("Real", "Integer", "Boolean") for i, v in enumerate(outputs) if v.type == kind]
    rows = np.array([[_unbits(x) for x in line.split()] for line in stdout.splitlines() if line.strip()])
    out = np.empty_like(rows)
    out[:, order] = rows
    return out


def in_c_host(command, fmu, pattern: str, table, workdir, saved_at: int = 0, library=None, env=None, resources=None):
    """Run ``pattern`` on ``fmu`` in the C host ``command`` (a list: ``[exe]`` or ``["wine", exe]``), with the
    binary ``library`` (default: this platform's in the FMU). Returns the rows as the Python pattern does."""
    import subprocess
    import zipfile

    from fmpy import read_model_description

    from orchestrator.engine import fmi3

    md = fmi3.scalar_view(read_model_description(str(fmu)))
    unzipped = Path(workdir) / Path(fmu).stem
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzipped)
    if library is None:
        from fmpy import platform, platform_tuple, sharedLibraryExtension

        folder = platform_tuple if fmi3.is_fmi3(md) else platform
        library = unzipped / "binaries" / folder / f"{md.coSimulation.modelIdentifier}{sharedLibraryExtension}"
    table = np.asarray(table, dtype=float)
    script = host_script(md, unzipped, pattern, table, saved_at, resources)
    proc = subprocess.run([*command, str(library)], input=script, capture_output=True, text=True, cwd=workdir,
                          env=env, timeout=900)
    if proc.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, command))} {pattern} on {Path(fmu).name}: exit {proc.returncode}\n"
                             f"{proc.stderr[-3000:]}")
    rows = host_rows(md, proc.stdout)
    n = len(table)
    return (rows[:n], rows[n:]) if pattern in ("state", "two") else rows
