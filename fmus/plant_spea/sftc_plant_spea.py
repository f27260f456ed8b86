"""FMU ``plant_spea``: the +SPEA redundant actuator with q units on a pendulum (Eqs. 8, 22-32).

Port counts follow q, fixed at build time (``python build_fmus.py --q 4``).
Thin wrapper: the ports and equations live in ``sftc_core.blocks.plant_spea``.
"""
from sftc_core.blocks.plant_spea import SpeaPlantBlock
from sftc_fmu import BlockSlave


class PlantSpea(BlockSlave):
    model_name = "plant_spea"
    description = "+SPEA: one rigid current-controlled unit and q-1 position-controlled elastic units on a pendulum"

    def make_block(self, config):
        return SpeaPlantBlock(config.get("q", 3))
