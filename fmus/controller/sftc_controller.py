"""FMU ``controller_<actuator>``: stiffness-fault-tolerant impedance controller.

One source for every topology; ``build_fmus.py`` writes the actuator into the
FMU's configuration. ``maccepa``: SEA law, Eqs. (1)-(3), (17), (33).
Thin wrapper: ports and control law live in ``sftc_core.blocks``.
"""
from sftc_core.blocks.controller_maccepa import MaccepaControllerBlock
from sftc_fmu import BlockSlave

_BLOCKS = {"maccepa": MaccepaControllerBlock}


class Controller(BlockSlave):
    model_name = "controller_maccepa"
    description = "Passivity-based impedance controller with trajectory generation and stiffness adaptation"

    def make_block(self, config):
        actuator = config.get("actuator", "maccepa")
        if actuator not in _BLOCKS:
            raise ValueError(f"controller: actuator {actuator!r} unknown; build with one of {sorted(_BLOCKS)}")
        return _BLOCKS[actuator]()
