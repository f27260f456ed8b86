"""FMU ``scenario_<actuator>``: reference trajectory, fault schedule and interaction torque.

One source for every actuator; ``build_fmus.py`` writes the fault channels
(MACCEPA: pretension ``P``) into the FMU's configuration.
Thin wrapper: ports and stimuli live in ``sftc_core.blocks.scenario``.
"""
from sftc_core.blocks.scenario import ScenarioBlock
from sftc_fmu import BlockSlave


class Scenario(BlockSlave):
    model_name = "scenario_maccepa"
    description = "Stimuli of an experiment: reference phi_o_d with derivatives, fault schedules, interaction torque"

    def make_block(self, config):
        return ScenarioBlock.from_config(config)
