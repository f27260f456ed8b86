"""FMU ``observer_spea_unit``: EKF for the spring stiffness of one +SPEA elastic unit (Section 4.4.2).

Instantiated once per elastic unit in the system. Thin wrapper: the ports and
the filter live in ``sftc_core.blocks.observer_spea``.
"""
from sftc_core.blocks.observer_spea import StiffnessObserverBlock
from sftc_fmu import BlockSlave


class ObserverSpeaUnit(BlockSlave):
    model_name = "observer_spea_unit"
    description = "Extended Kalman filter for the stiffness k_j of one +SPEA elastic unit (Eqs. 45-50)"

    def make_block(self, config):
        return StiffnessObserverBlock()
