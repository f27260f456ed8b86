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

SYSTEMS = {
    "maccepa": (MACCEPA_COMPONENTS, MACCEPA_CONNECTIONS),
}
