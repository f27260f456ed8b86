"""Port groups used by several blocks (MACCEPA model parameters, load)."""
from __future__ import annotations

from ..loads import GravityLoad
from ..maccepa import InputFriction, MaccepaGeometry, MaccepaParams
from ..ports import parameter

_G = MaccepaGeometry()
_F = InputFriction()
_L = GravityLoad()


def maccepa_geometry_ports() -> tuple:
    """Spring and lever geometry, Table 1."""
    return (
        parameter("k", _G.spring_stiffness, "N/m", "linear spring stiffness k (Table 1)", min=0.0),
        parameter("L_C", _G.lever_arm, "m", "lever arm segment length L_C (Table 1)", min=0.0),
        parameter("L_D", _G.output_link, "m", "output link length L_D (Table 1)", min=0.0),
    )


def input_friction_ports() -> tuple:
    """Input friction, Eq. (21)."""
    return (
        parameter("mu_c", _F.coulomb, "N.m", "Coulomb friction coefficient mu_c, Eq. (21)", min=0.0),
        parameter("mu_v", _F.viscous, "N.m.s/rad", "viscous friction coefficient mu_v, Eq. (21) (Table 1)", min=0.0),
        parameter("S", _F.shape, "s/rad", "tanh shape factor S of the Coulomb term, Eq. (21)", min=0.0),
    )


def load_ports(mass: float = _L.mass, length: float = _L.length) -> tuple:
    """Output load, Eq. (20) (pendulum) or Eq. (51) (lever)."""
    return (
        parameter("load", "pendulum", "", "output load: 'pendulum' (Eq. 20, hangs at phi_o = 0) or 'lever' (Eq. 51, horizontal at phi_o = 0)"),
        parameter("m", mass, "kg", "load mass m", min=0.0),
        parameter("l", length, "m", "distance from the axis to the load's centre of mass l", min=0.0),
        parameter("g", _L.gravity, "m/s2", "gravitational acceleration g", min=0.0),
    )


def geometry_from(block) -> MaccepaGeometry:
    return MaccepaGeometry(block.k, block.L_C, block.L_D)


def friction_from(block) -> InputFriction:
    return InputFriction(block.mu_c, block.mu_v, block.S)


def load_from(block) -> GravityLoad:
    return GravityLoad(block.load, block.m, block.l, block.g)


def maccepa_params_from(block) -> MaccepaParams:
    """Build :class:`MaccepaParams` from a block's parameter attributes (needs ``J_i``)."""
    return MaccepaParams(geometry_from(block), block.J_i, friction_from(block), load_from(block))


#: What ``J_i_d = 0`` means, in both controllers' port descriptions and docs/reference/contract.md
NO_SHAPING = "0 means J_i,d = J_i (no inertia shaping)"


def desired_inertia_port(default: float):
    """The ``J_i_d`` parameter of both controllers: J_i,d [kg m^2] of Eq. (1), 0 for no inertia shaping."""
    return parameter("J_i_d", default, "kg.m2", f"desired (shaped) inertia J_i,d, Eq. (1); {NO_SHAPING}", min=0.0)


def desired_inertia_from(block):
    """The controller settings' ``desired_inertia`` from the ``J_i_d`` port: None (J_i,d = J_i) for 0.

    Any other value goes to the settings, which refuse what is not a finite number > 0."""
    return None if block.J_i_d == 0.0 else block.J_i_d
