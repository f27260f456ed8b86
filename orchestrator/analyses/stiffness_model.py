"""What the models predict for the static interaction-stiffness experiment (:mod:`.stiffness`).

The static points of the SEA experiment (the lever angle at which the
actuator's elastic torque balances gravity and tau_int, by Newton-Raphson),
the Eq. (12) bounds on k_int,d checked before anything runs
(:func:`check_bounds`), the static equilibrium plant and observers start
from, and the expected stiffness (Eq. (16) with the k_c of Eq. (17)) with the
period of the loop's slowest oscillatory mode, over which :mod:`.stiffness`
averages each level.
"""
from __future__ import annotations

import math

from sftc_core.blocks.common import desired_inertia_from, maccepa_params_from
from sftc_core.blocks.spea_common import spea_params_from
from sftc_core.controller_pea import PeaControlSettings, allocate
from sftc_core.controller_sea import SeaControlSettings
from sftc_core.errors import ParameterError
from sftc_core.impedance import adapt_pea, adapt_sea, interaction_stiffness_pea, interaction_stiffness_sea
from sftc_core.newton import solve_increasing
from sftc_core.stability import OperatingPoint, analyse
from sftc_core.stability_pea import PeaOperatingPoint
from sftc_core.stability_pea import analyse as analyse_pea

from ..system.contract import components_by_contract
from .stability_check import block_with


def _components(master):
    return components_by_contract(master)


def _sea_static_points(master, k_int_d, torques, pretensions):
    """Predicted static points ``(P, tau, alpha, k_s)`` of the SEA experiment (phi~_o = tau / (k_int,d + k_g))."""
    from sftc_core.blocks.plant_maccepa import MaccepaPlantBlock
    from sftc_core.blocks.scenario import ScenarioBlock

    by = _components(master)
    plant = block_with(MaccepaPlantBlock(), master.parameters.get(by["plant_maccepa"], {}))
    scen = block_with(ScenarioBlock(), master.parameters.get(by["scenario_maccepa"], {}))
    params = maccepa_params_from(plant)
    geo, load = params.geometry, params.load
    ref = scen.ref_offset
    points = []
    for p in pretensions:
        for tau in (0.0, *torques):
            phi_o = ref - tau / (k_int_d + load.torque_slope(ref))
            target = load.torque(phi_o) + tau
            alpha = solve_increasing(lambda a: geo.elastic_torque(a, p), lambda a: geo.stiffness(a, p), target, 0.0, -1.4, 1.4).root
            points.append((p, tau, alpha, geo.stiffness(alpha, p)))
    return params, ref, points


def check_bounds(actuator: str, master, k_int_d: float, torques, fault_value: float, allow_saturation: bool = False) -> bool:
    """Eq. (12) for the experiment: raise :class:`ParameterError` (component, parameter, allowed range) if
    ``k_int_d`` is outside, unless ``allow_saturation``; return True if the documented saturation will act."""
    by = _components(master)
    ctrl_params = master.parameters.get(by[f"controller_{actuator}"], {})
    if actuator == "maccepa":
        ratio = ctrl_params.get("k_s_min_ratio", SeaControlSettings().min_stiffness_ratio)
        p0 = master.parameters.get(by["scenario_maccepa"], {}).get("P_initial", 3.8e-3)
        _, _, points = _sea_static_points(master, k_int_d, torques, (p0, fault_value))
        p_min, tau_min, _, k_min = min(points, key=lambda x: x[3])
        bound = k_min / ratio
        if k_int_d <= bound and k_int_d > 0.0:
            return False
        if allow_saturation and k_int_d > 0.0:
            return True
        raise ParameterError(
            f"{master.scenario.path.name}: component 'controller' (controller_maccepa), parameter k_int_d = {k_int_d:g} N.m/rad is outside the Eq. (12) "
            f"bound for this experiment: the SEA needs 0 < k_int,d < k_s and the controller holds k_s >= k_s_min_ratio k_int,d "
            f"(ratio {ratio:g}); k_s falls to {k_min:.1f} N.m/rad (P = {p_min * 1e3:.2f} mm, tau_int = {tau_min:+g} N m), so "
            f"k_int_d must lie in (0, {bound:.1f}] N.m/rad; choose --k-int in that range, or pass --allow-saturation to "
            "measure the documented saturation (k_s held at k_s_min_ratio k_int,d)")
    k_min_c = ctrl_params.get("k_c_min", PeaControlSettings().min_virtual_stiffness)
    k_before = _spea_stiffness(master)
    k_after = [fault_value] + k_before[1:]
    k_s_max = max(sum(k_before), sum(k_after))
    bound = k_s_max + k_min_c
    if k_int_d > bound:
        return False
    if allow_saturation:
        return True
    raise ParameterError(
        f"{master.scenario.path.name}: component 'controller' (controller_spea), parameter k_int_d = {k_int_d:g} N.m/rad is outside the Eq. (12) bound "
        f"for this experiment: the PEA needs k_int,d > k_s + k_c_min, and k_s = sum k_j reaches {k_s_max:.2f} N.m/rad, "
        f"so k_int_d must lie in ({bound:.2f}, inf) N.m/rad; choose --k-int above that, or pass --allow-saturation to "
        "measure the documented saturation (k_c held at k_c_min)")


def _spea_stiffness(master) -> list:
    by = _components(master)
    scen = master.parameters.get(by["scenario_spea"], {})
    names = [v.name for v in master.fmus[by["scenario_spea"]].md.modelVariables
             if v.name.startswith("k_") and v.name.endswith("_initial")]
    names.sort(key=lambda n: int(n.split("_")[1]))
    return [scen.get(n, float(master.fmus[by["scenario_spea"]].variables[n].start)) for n in names]


def initial_state(actuator: str, master) -> list:
    """Overrides that start plant and observers at the static equilibrium of the reference."""
    by = _components(master)
    if actuator == "maccepa":
        p0 = master.parameters.get(by["scenario_maccepa"], {}).get("P_initial", 3.8e-3)
        params, ref, points = _sea_static_points(master, 1.0, (), (p0,))
        return [f"plant.phi_o_0={ref!r}", f"plant.phi_i_0={ref + points[0][2]!r}"]
    from sftc_core.blocks.plant_spea import SpeaPlantBlock
    from sftc_core.blocks.scenario import ScenarioBlock
    from sftc_core.blocks.registry import spea_faults

    k = _spea_stiffness(master)
    q = len(k) + 1
    plant = block_with(SpeaPlantBlock(q), master.parameters.get(by["plant_spea"], {}))
    scen = block_with(ScenarioBlock(spea_faults(q)), master.parameters.get(by["scenario_spea"], {}))
    params = spea_params_from(plant)
    ref = scen.ref_offset
    alloc = master.parameters.get(by["controller_spea"], {}).get("allocation", "least-squares")
    phi = allocate(alloc, k, ref, params.load.torque(ref))
    out = [f"plant.phi_o_0={ref!r}"]
    for j, pj in enumerate(phi, start=1):
        out += [f"plant.phi_{j}_0={pj!r}", f"observer_{j}.phi_o_0={ref!r}", f"observer_{j}.phi_j_0={pj!r}"]
    return out


def expected_and_period(actuator, master, k_int_d, fault_value, phase):
    """Expected stiffness (Eq. 16 with the k_c the controller will use) and the slowest mode's period [s]."""
    by = _components(master)
    ctrl = master.parameters.get(by[f"controller_{actuator}"], {})
    if actuator == "maccepa":
        from sftc_core.blocks.controller_maccepa import MaccepaControllerBlock

        c = block_with(MaccepaControllerBlock(), ctrl)
        settings = SeaControlSettings(desired_inertia=desired_inertia_from(c), damping=c.d_c, interaction_stiffness=k_int_d,
                                      min_stiffness_ratio=c.k_s_min_ratio)
        p0 = master.parameters.get(by["scenario_maccepa"], {}).get("P_initial", 3.8e-3)
        p = p0 if phase == "before" else fault_value
        params, ref, points = _sea_static_points(master, k_int_d, (), (p,))
        spec = analyse(params, settings, OperatingPoint(ref, p, 0.0))
        a = adapt_sea(spec.k_s, k_int_d, c.k_s_min_ratio)
        expected = interaction_stiffness_sea(spec.k_s, a.k_c)
    else:
        from sftc_core.blocks.controller_spea import SpeaControllerBlock
        from sftc_core.blocks.plant_spea import SpeaPlantBlock

        k = _spea_stiffness(master)
        if phase == "after":
            k = [fault_value] + k[1:]
        q = len(k) + 1
        c = block_with(SpeaControllerBlock(q), ctrl)
        plant = block_with(SpeaPlantBlock(q), master.parameters.get(by["plant_spea"], {}))
        params = spea_params_from(plant)
        settings = PeaControlSettings(desired_inertia=desired_inertia_from(c), damping=c.d_c,
                                      interaction_stiffness=k_int_d, min_virtual_stiffness=c.k_c_min)
        ref = master.parameters.get(by["scenario_spea"], {}).get("ref_offset", 0.0)
        spec = analyse_pea(params, settings, PeaOperatingPoint(ref, tuple(k), params.efficiency, params.efficiency))
        expected = interaction_stiffness_pea(sum(k), adapt_pea(sum(k), k_int_d, c.k_c_min).k_c)
    osc = [z for z in spec.continuous if abs(z.imag) > 1e-6]
    slow = max(osc, key=lambda z: z.real) if osc else None
    period = 2.0 * math.pi / abs(slow.imag) if slow is not None else 0.5
    return expected, period

