"""The golden references of tests/references/ (see its README.md): read them, and regenerate them.

    python3 tests/golden.py             # the references again from the input tables; prints what changed
    python3 tests/golden.py --inputs    # the input tables again too, from the in-process runs
    python3 tests/golden.py --check     # only print what would change; exit 1 if anything would

Per Python FMU ``<name>`` (its native twin ``<name>_c`` shares it): ``<name>/inputs.csv``, the inputs it read
in the first 2 s of the in-process run of its system (``time`` and one column per input, in the FMU's order),
and ``<name>/reference.csv``, the outputs of the Python FMU (FMI 2.0, through fmpy) fed that table every step
(``calling_patterns.every_step``): row k holds the outputs got at ``t_k = k h`` after the set of row k, before
the step. Numbers are written with ``repr``: reading them back gives the same bits. No test writes here.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
for _p in (str(ROOT), str(ROOT / "tests")):
    if _p not in sys.path:
        sys.path.insert(0, _p)

from calling_patterns import H, TWINS, every_step  # noqa: E402

REFERENCES = ROOT / "tests" / "references"
#: the run each FMU's inputs come from: Python FMU -> (scenario, component in its system)
SOURCES = {"plant_maccepa": ("maccepa_fig5", "plant"), "observer_maccepa": ("maccepa_fig5", "observer"),
           "controller_maccepa": ("maccepa_fig5", "controller"), "scenario_maccepa": ("maccepa_fig5", "scenario"),
           "plant_spea": ("spea_fig8", "plant"), "observer_spea_unit": ("spea_fig8", "observer_1"),
           "controller_spea": ("spea_fig8", "controller"), "scenario_spea": ("spea_fig8", "scenario")}
DURATION = 2.0  # [s] of every input table
assert set(SOURCES) == set(TWINS)


def read_table(path: Path):
    """``(column names after time, array of those columns)`` of a reference CSV (the time column checked)."""
    with open(path, encoding="utf-8") as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if names[0] != "time" or not np.array_equal(data[:, 0], np.arange(len(data)) * H):
        raise ValueError(f"{path}: the first column must be time = k * {H} s")
    return names[1:], data[:, 1:]


def inputs(name: str, rows: int | None = None):
    """The input table of ``name`` (a Python FMU or its twin): ``(names, array)``, its first ``rows`` rows."""
    names, data = read_table(REFERENCES / name.removesuffix("_c") / "inputs.csv")
    return names, data[:rows]


def reference(name: str, rows: int | None = None):
    names, data = read_table(REFERENCES / name.removesuffix("_c") / "reference.csv")
    return names, data[:rows]


def _format(value) -> str:
    value = float(value)
    return str(int(value)) if value.is_integer() and abs(value) < 2 ** 53 else repr(value)


def write_table(path: Path, names, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(["time", *names]) + "\n")
        for k, row in enumerate(data):
            f.write(",".join([repr(k * H), *(_format(v) for v in row)]) + "\n")


def record_inputs(name: str, input_names):
    """The inputs ``name`` read in the first DURATION s of its system's in-process run, in ``input_names``' order."""
    from native_drive import recorded_run

    scenario, component = SOURCES[name]
    _, linked, data, _, _ = recorded_run(scenario, component, stop_time=DURATION)
    missing = sorted(set(input_names) - set(linked))
    if missing:
        raise SystemExit(f"{name}: inputs {', '.join(missing)} are not connected in {scenario}")
    return data[:, [linked.index(n) for n in input_names]]


def difference(path: Path, names, data) -> str:
    """What writing ``names, data`` to ``path`` changes, in one line."""
    if not path.is_file():
        return "new"
    old_names, old = read_table(path)
    if old_names != names or old.shape != data.shape:
        return f"columns or rows changed: {old_names} {old.shape} -> {names} {data.shape}"
    changed = [(n, int(np.sum(old[:, i] != data[:, i])), float(np.nanmax(np.abs(old[:, i] - data[:, i]))))
               for i, n in enumerate(names) if not np.array_equal(old[:, i], data[:, i], equal_nan=True)]
    if not changed:
        return "unchanged"
    return "; ".join(f"{n}: {count} rows, largest change {big:.3g}" for n, count, big in changed)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--inputs", action="store_true", help="record the input tables again from the runs")
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a reference would change")
    parser.add_argument("--only", nargs="+", metavar="FMU", choices=sorted(SOURCES), help="only these FMUs")
    args = parser.parse_args(argv)
    import build_fmus

    paths = {p.stem: p for p in build_fmus.build(build_fmus.DEFAULT_OUT, only=args.only and list(args.only),
                                                 quiet=True)}
    from calling_patterns import Host

    changed = False

    def report(path: Path, names, data) -> None:
        nonlocal changed
        what = difference(path, names, data)
        print(f"{path.parent.name}/{path.name}: {what}")
        changed |= what != "unchanged"
        if not args.check:
            write_table(path, names, data)

    for name in args.only or sorted(SOURCES):
        host = Host(paths[name])
        input_names, output_names = host.input_names, host.output_names
        host.close()
        folder = REFERENCES / name
        if args.inputs or not (folder / "inputs.csv").is_file():
            table = record_inputs(name, input_names) if input_names else np.empty((int(round(DURATION / H)), 0))
            report(folder / "inputs.csv", input_names, table)
            names = input_names
        else:
            names, table = read_table(folder / "inputs.csv")
        if names != input_names:
            raise SystemExit(f"{folder / 'inputs.csv'}: columns {names}, the FMU's inputs are {input_names}; "
                             "record them again with --inputs")
        result = every_step(paths[name], table)
        report(folder / "reference.csv", output_names, result)
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
