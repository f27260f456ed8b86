"""What the plants' optimised integrators save per co-simulation step, side by side with the readable form.

    python3 benchmarks/bench_plants.py [--seconds 10] [--repeats 5]

``MaccepaPlant`` and ``SpeaPlant`` (q = 3) step with one hand-optimised RK4
each, pinned bit for bit to the readable form (``derivatives`` through
:func:`sftc_core.integrator.rk4`) by ``tests/core/test_fast_paths.py``. The project
keeps such a variant only where it saves at least 10 % of a co-simulation step.
For Fig. 5 and Fig. 8, in one process with the contenders alternating
(medians of ``--repeats``):

* the in-process loop (the same blocks, no FMI: the floor of a Python
  co-simulation step), us per step, with the optimised plant;
* the plant block's ``do_step`` on the inputs the plant read in that loop,
  optimised and readable, us per step;
* the saving: (readable - optimised) / (the loop's step with the readable
  plant), i.e. the share of a step the optimised form removes.

Prints the table with the machine and its load, and writes it to
``benchmarks/latest_plants.txt``.
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.bench_native import python_block_us, recorded  # noqa: E402
from benchmarks.run import _inprocess_wall, machine  # noqa: E402

H = 1e-3
SYSTEMS = (("Fig. 5 MACCEPA", "maccepa_fig5", "plant_maccepa"), ("Fig. 8 +SPEA", "spea_fig8", "plant_spea"))
THRESHOLD = 0.10  # keep an optimised variant only where it saves >= 10 % of a step


def readable(block) -> None:
    """Switch a plant block to the readable integrator (``derivatives`` through ``rk4``)."""
    block.plant.optimised = False


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    steps = int(round(args.seconds / H))
    lines = [f"# plants' optimised integrators vs the readable form, {args.seconds:g} s simulated at 1 ms, "
             f"{args.repeats} alternating repeats (medians)", f"# machine: {machine()}", "",
             "| system | in-process loop [us/step] | plant do_step optimised [us] | readable [us] | "
             "saving [% of a step with the readable plant] | kept (>= 10 %) |", "|---|---|---|---|---|---|"]
    for title, scenario, contract in SYSTEMS:
        parameters, input_names, inputs = recorded(scenario, "plant", steps)
        loop, fast, plain = [], [], []
        for _ in range(args.repeats):
            loop.append(_inprocess_wall(ROOT / "scenarios" / f"{scenario}.toml", args.seconds) / steps * 1e6)
            fast.append(python_block_us(contract, parameters, input_names, inputs, steps))
            plain.append(python_block_us(contract, parameters, input_names, inputs, steps, readable))
        loop_us, fast_us, plain_us = (statistics.median(v) for v in (loop, fast, plain))
        saving = (plain_us - fast_us) / (loop_us + plain_us - fast_us)
        lines.append(f"| {title} | {loop_us:.1f} | {fast_us:.1f} | {plain_us:.1f} | {100 * saving:.0f} | "
                     f"{'yes' if saving >= THRESHOLD else 'no'} |")
    text = "\n".join(lines) + "\n"
    print(text)
    (ROOT / "benchmarks" / "latest_plants.txt").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
