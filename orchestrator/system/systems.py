"""The systems the project ships: components and their connections.

``systems/<name>.ssd`` is generated from these lists and the built FMUs by
``python -m orchestrator write-ssd``; the ``.ssd`` is what the master reads.
"""
from __future__ import annotations

_REFERENCE = ("phi_o_d", "dphi_o_d", "ddphi_o_d", "d3phi_o_d", "d4phi_o_d")

MACCEPA_COMPONENTS = {
    "plant": "plant_maccepa",
    "observer": "observer_maccepa",
    "controller": "controller_maccepa",
    "scenario": "scenario_maccepa",
}

MACCEPA_CONNECTIONS = (
    *(("scenario", r, "controller", r) for r in _REFERENCE),
    ("scenario", "P", "plant", "P"),
    ("scenario", "tau_int", "plant", "tau_int"),
    *(("plant", s, "observer", s) for s in ("phi_o", "phi_i", "dphi_i", "tau_i_meas")),
    *(("plant", s, "controller", s) for s in ("phi_o", "phi_i", "dphi_o", "dphi_i")),
    ("observer", "P_hat", "controller", "P_hat"),
    ("observer", "k_s_hat", "controller", "k_s_hat"),
    ("controller", "tau_i", "plant", "tau_i"),
)



def spea_components(q: int = 3) -> dict:
    """+SPEA: plant, one stiffness observer per elastic unit, controller, scenario."""
    return {"plant": "plant_spea", **{f"observer_{j}": "observer_spea_unit" for j in range(1, q)},
            "controller": "controller_spea", "scenario": "scenario_spea"}


def spea_connections(q: int = 3) -> tuple:
    units = range(1, q)
    return (
        *(("scenario", r, "controller", r) for r in _REFERENCE[:3]),
        *(("scenario", f"k_{j}", "plant", f"k_{j}") for j in units),
        ("scenario", "tau_int", "plant", "tau_int"),
        *(c for j in units for c in (("plant", "phi_o", f"observer_{j}", "phi_o"),
                                      ("plant", f"phi_{j}", f"observer_{j}", "phi_j"),
                                      ("plant", f"I_{j}", f"observer_{j}", "I_j"))),
        *(("plant", s, "controller", s) for s in ("phi_o", "dphi_o", *(f"phi_{j}" for j in units), "tau_o")),
        *((f"observer_{j}", "k_hat", "controller", f"k_hat_{j}") for j in units),
        ("controller", "I_q", "plant", "I_q"),
        *(("controller", f"phi_d_{j}", "plant", f"phi_d_{j}") for j in units),
    )


def systems(q: int = 3) -> dict:
    """``{name: (components, connections)}`` of the shipped systems, the +SPEA with ``q`` units (q >= 2)."""
    return {"maccepa": (MACCEPA_COMPONENTS, MACCEPA_CONNECTIONS), "spea": (spea_components(q), spea_connections(q))}


SYSTEMS = systems(3)
