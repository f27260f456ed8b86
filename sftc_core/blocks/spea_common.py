"""Port groups of the +SPEA blocks (Table 2)."""
from __future__ import annotations

from ..loads import GravityLoad
from ..ports import parameter
from ..spea import SpeaParams

_P = SpeaParams()


def spea_motor_ports() -> tuple:
    """Motor and transmission of one unit type, Table 2."""
    return (
        parameter("J_m", _P.motor_inertia, "kg.m2", "motor + transmission inertia J_m (Table 2)", min=0.0),
        parameter("B_m", _P.motor_damping, "N.m.s/rad", "motor viscous friction B_m (Table 2; mu_v,m of Eq. 25)", min=0.0),
        parameter("K_M", _P.torque_constant, "N.m/A", "motor torque constant K_M (Table 2)", min=0.0),
        parameter("r", _P.ratio, "", "transmission reduction ratio r (Table 2)", min=0.0),
        parameter("eta", _P.efficiency, "", "maximum transmission efficiency eta, Eqs. (28), (32) (Table 2)", min=0.0, max=1.0),
    )


def spea_load_ports() -> tuple:
    return (
        parameter("m", _P.load.mass, "kg", "pendulum mass m (Table 2)", min=0.0),
        parameter("l", _P.load.length, "m", "distance to the pendulum's centre of mass l (Table 2)", min=0.0),
        parameter("g", _P.load.gravity, "m/s2", "gravitational acceleration g", min=0.0),
    )


def spea_params_from(block, with_load: bool = True) -> SpeaParams:
    load = GravityLoad("pendulum", block.m, block.l, block.g) if with_load else _P.load
    return SpeaParams(block.J_m, block.B_m, block.K_M, block.r, block.eta, load)
