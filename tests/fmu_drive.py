"""Test helper: drive one FMU open loop through the master's FmuInstance (the calls the master makes)."""
import numpy as np

from orchestrator.engine.fmu import FmuInstance

H = 1e-3


def open_loop(path, n_steps, input_names, output_names, inputs, parameters=None, step=H):
    """``n_steps`` steps of ``step`` [s] with ``inputs(t) -> values of input_names``; the outputs per step.

    Row 0 holds the outputs after initialisation, row ``k + 1`` those after the step from ``k * step``.
    """
    inst = FmuInstance("plant", path)
    inst.instantiate()
    try:
        for name, value in (parameters or {}).items():
            inst.set_start_value(name, value)
        inst.setup(0.0, n_steps * step)
        inst.enter_initialization()
        inst.exit_initialization()
        u, y = inst.batch("Real", input_names), inst.batch("Real", output_names)
        out = np.empty((n_steps + 1, len(output_names)))
        out[0] = inst.get(y, 0.0)[:]
        for k in range(n_steps):
            t = k * step
            u.values[:] = inputs(t)
            inst.set(u, t)
            inst.do_step(t, step)
            out[k + 1] = inst.get(y, t + step)[:]
        return out
    finally:
        inst.close()
