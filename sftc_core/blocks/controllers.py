"""Which controller block a controller FMU wraps, by build configuration.

Kept apart from :mod:`.registry` (which imports every block, the Kalman
filters and with them numpy, scipy and filterpy) so the controller FMUs import
only the controller blocks and need no third-party package at run time.
"""
from __future__ import annotations

from .controller_maccepa import MaccepaControllerBlock
from .controller_spea import SpeaControllerBlock

DEFAULT_Q = 3


def controller_block(config: dict):
    """The controller block for a build configuration: ``{"actuator": "maccepa"}`` or ``{"actuator": "spea", "q": 3}``."""
    actuator = config.get("actuator", "maccepa")
    if actuator == "maccepa":
        return MaccepaControllerBlock()
    if actuator == "spea":
        return SpeaControllerBlock(config.get("q", DEFAULT_Q))
    raise ValueError(f"controller: actuator {actuator!r} unknown; use 'maccepa' or 'spea'")
