"""FMU ``plant_maccepa``: the MACCEPA series elastic actuator on a pendulum or lever (Eq. 6).

Thin wrapper: the ports and equations live in ``sftc_core.blocks.plant_maccepa``.
"""
from sftc_core.blocks.plant_maccepa import MaccepaPlantBlock
from sftc_fmu import BlockSlave


class PlantMaccepa(BlockSlave):
    model_name = "plant_maccepa"
    description = "MACCEPA nonlinear series elastic actuator with pendulum/lever load, pretension fault port (Eqs. 6, 18-21)"

    def make_block(self, config):
        return MaccepaPlantBlock()
