"""FMU ``observer_maccepa``: UKF estimating the MACCEPA spring pretension (Section 4.4.1).

Thin wrapper: the ports and the filter live in ``sftc_core.blocks.observer_maccepa``.
"""
from sftc_core.blocks.observer_maccepa import PretensionObserverBlock
from sftc_fmu import BlockSlave


class ObserverMaccepa(BlockSlave):
    model_name = "observer_maccepa"
    description = "Unscented Kalman filter for the MACCEPA pretension P and stiffness k_s (Eqs. 37-44)"

    def make_block(self, config):
        return PretensionObserverBlock()
