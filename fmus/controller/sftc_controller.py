"""FMU ``controller_<actuator>``: stiffness-fault-tolerant impedance controller.

One source for every topology; ``build_fmus.py`` writes the actuator into the
FMU's configuration: ``maccepa`` -- SEA law, Eqs. (1)-(3), (17), (33);
``spea`` -- PEA law with control allocation, Eqs. (1), (2), (17), (34).
Thin wrapper: ports and control laws live in ``sftc_core.blocks``.
"""
from sftc_core.blocks.controllers import controller_block
from sftc_fmu import BlockSlave


class Controller(BlockSlave):
    model_name = "controller_maccepa"
    description = "Passivity-based impedance controller with trajectory generation and stiffness adaptation"

    def make_block(self, config):
        return controller_block(config)
