"""Fire-monitor jet: reaction force, direction, lever arms and generalised forces (eqs 1–5, 30).

Flow is carried in **litres per second** (``flow_lps``) everywhere. Section 4 of the paper
says 0–120 L/min, which gives F ≈ 1.3 N at A_e = 3.11e-3 m² and cannot disturb a 30 t truck;
the introduction's 30–120 L/s gives kilonewtons, which is what a fire monitor produces and
what the fire service's nozzle-reaction rule predicts (errata 13; ``docs/model.md``).

Geometry (body frame of :mod:`truck_env.physics.plant`: x forward, y left, z up, origin chassis CG),
with ``s = BoomParams.boom_sign`` (−1 for the default ``geometry="paper"``: hinge d ahead of
the CG, boom rearward at γ = 0; +1 for ``"rear_hinge"``: hinge d behind, boom forward):
nozzle ``r = (−s d + s B cosδ cosγ, −s B cosδ sinγ, h_hinge + B sinδ)``; water leaves along
``u = (s cosα sin(β+γ), s cosα cos(β+γ), sinα)``. The slew γ and the azimuth β turn the same
way (clockwise seen from above), so the monitor turns with the boom and ``β + γ`` is the
water's azimuth in the boom's frame. With ``s = −1`` the pitch and roll terms are exactly those
of eqs 4–5 (errata 15–16 applied). The reaction force on
the truck is ``f = −F_l u`` (it points against the water, eq 1). Its generalised force on the
body is ``w = [f_z, (r × f)_y, (r × f)_x]`` for (heave, pitch, roll), by virtual work with the
plant's pitch-nose-down / roll-left-up convention. Eqs 3–5 and 30 are special cases (see tests).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba.extending import register_jitable

from .params import BoomParams, TruckParams

LPS_PER_M3S = 1000.0
"""Litres per second in one cubic metre per second."""


def jet_reaction_force_n(flow_lps: np.ndarray | float, outlet_area_m2: float,
                         density_kg_m3: float = 1000.0) -> np.ndarray | float:
    """Steady free-jet reaction F_l = ρ u² A_e = ρ Q²/A_e [N] (eq 2 with p_e = p_a, errata 12).

    ``flow_lps`` may be an array; negative flow is rejected.
    """
    q = np.asarray(flow_lps, dtype=float)
    if np.any(~np.isfinite(q)) or np.any(q < 0.0):
        raise ValueError(f"flow_lps must be finite and >= 0, got min {np.min(q)!r}")
    q_m3s = q / LPS_PER_M3S
    force = density_kg_m3 * q_m3s * q_m3s / outlet_area_m2
    return float(force) if force.ndim == 0 else force


@dataclass(frozen=True)
class BoomPose:
    """Instantaneous boom and monitor angles [rad] (the four prescribed DOFs, errata 17).

    Fields may be floats or equal-shaped arrays (one pose per time sample or per truck).
    """

    luffing_rad: np.ndarray | float
    rotation_rad: np.ndarray | float
    jet_elevation_rad: np.ndarray | float
    jet_azimuth_rad: np.ndarray | float

    @classmethod
    def nominal(cls, boom: BoomParams) -> BoomPose:
        return cls(boom.luffing_rad, boom.rotation_rad, boom.jet_elevation_rad,
                   boom.jet_azimuth_rad)


def hinge_position_m(boom: BoomParams) -> np.ndarray:
    """Boom hinge (turntable) position (3,) in the body frame [m]: x = −s·d."""
    return np.array([-boom.boom_sign * boom.hinge_distance_m, 0.0, boom.hinge_height_m])


@register_jitable
def nozzle_xyz(s: float, length: float, hinge_d: float, hinge_h: float, cd: Any, sd: Any,
               cg: Any, sg: Any) -> tuple[Any, Any, Any]:
    """The nozzle's (x, y, z) [m] from the boom sign s, its length, the hinge's distance and
    height [m] and cos/sin of δ and γ (floats or arrays; callable from compiled code)."""
    return (s * (-hinge_d + length * cd * cg),
            -s * length * cd * sg,  # γ clockwise, like β
            hinge_h + length * sd)


@register_jitable
def reaction_xyz(s: float, ca: Any, sa: Any, s_psi: Any, c_psi: Any) -> tuple[Any, Any, Any]:
    """The reaction's unit vector from cos/sin of α and of ψ = β + γ (floats or arrays)."""
    return -(s * ca * s_psi), -(s * ca * c_psi), -sa


@register_jitable
def lever_arms_xyz(x: Any, y: Any, z: Any, fx: Any, fy: Any, fz: Any) -> tuple[Any, Any, Any]:
    """[f_z, (r × f)_y, (r × f)_x]: heave; pitch z f_x − x f_z; roll y f_z − z f_y."""
    return fz, z * fx - x * fz, y * fz - z * fy


@register_jitable
def lever_arms_at(s: float, length: float, hinge_d: float, hinge_h: float, luffing: float,
                  rotation: float, elevation: float, azimuth: float
                  ) -> tuple[float, float, float]:
    """:func:`jet_lever_arms` of one pose [rad] on floats (``math``: the same values as
    numpy's here), the boom as in :func:`nozzle_xyz`; callable from compiled code."""
    psi = azimuth + rotation
    x, y, z = nozzle_xyz(s, length, hinge_d, hinge_h, math.cos(luffing), math.sin(luffing),
                         math.cos(rotation), math.sin(rotation))
    fx, fy, fz = reaction_xyz(s, math.cos(elevation), math.sin(elevation), math.sin(psi),
                              math.cos(psi))
    return lever_arms_xyz(x, y, z, fx, fy, fz)


def boom_floats(boom: BoomParams) -> tuple[float, float, float, float]:
    """(s, length, hinge distance, hinge height) of :func:`nozzle_xyz` and
    :func:`lever_arms_at`."""
    return boom.boom_sign, boom.boom_length_m, boom.hinge_distance_m, boom.hinge_height_m


def _stacked(parts: tuple[Any, Any, Any]) -> np.ndarray:
    return np.stack(np.broadcast_arrays(*parts), axis=-1)


def _nozzle_of(boom: BoomParams, pose: BoomPose) -> tuple[Any, Any, Any]:
    return nozzle_xyz(*boom_floats(boom), np.cos(pose.luffing_rad), np.sin(pose.luffing_rad),
                      np.cos(pose.rotation_rad), np.sin(pose.rotation_rad))


def _reaction_of(boom: BoomParams, pose: BoomPose) -> tuple[Any, Any, Any]:
    psi = np.add(pose.jet_azimuth_rad, pose.rotation_rad)
    return reaction_xyz(boom.boom_sign, np.cos(pose.jet_elevation_rad),
                        np.sin(pose.jet_elevation_rad), np.sin(psi), np.cos(psi))


def nozzle_position_m(boom: BoomParams, pose: BoomPose) -> np.ndarray:
    """Nozzle position r (…, 3) in the body frame [m]."""
    return _stacked(_nozzle_of(boom, pose))


def reaction_direction(boom: BoomParams, pose: BoomPose) -> np.ndarray:
    """Unit vector (…, 3) of the reaction force on the truck (opposite to the water)."""
    return _stacked(_reaction_of(boom, pose))


def jet_lever_arms(boom: BoomParams, pose: BoomPose) -> np.ndarray:
    """Generalised jet force per newton of reaction, ``w / F_l`` (…, 3): [1, m, m].

    Heave component f_z; pitch (r × f)_y = z f_x − x f_z; roll (r × f)_x = y f_z − z f_y.
    """
    return _stacked(jet_lever_arm_parts(boom, pose))


def jet_lever_arm_parts(boom: BoomParams, pose: BoomPose) -> tuple[Any, Any, Any]:
    """:func:`jet_lever_arms`' three components, not stacked (floats or arrays)."""
    return lever_arms_xyz(*_nozzle_of(boom, pose), *_reaction_of(boom, pose))


def jet_lever_arms_floats(boom: BoomParams, luffing_rad: float, rotation_rad: float,
                          jet_elevation_rad: float, jet_azimuth_rad: float
                          ) -> tuple[float, float, float]:
    """:func:`jet_lever_arms` of one pose on Python floats (the same values; ~1 µs against
    ~14 µs for numpy on one pose), for a controller's per-call use."""
    return lever_arms_at(*boom_floats(boom), luffing_rad, rotation_rad, jet_elevation_rad,
                         jet_azimuth_rad)


def jet_generalised_force(force_n: np.ndarray | float, boom: BoomParams,
                          pose: BoomPose) -> np.ndarray:
    """w = F_l · arms: [heave N, pitch N·m, roll N·m] (…, 3) (eqs 3–5 jet terms, corrected)."""
    return np.asarray(force_n, dtype=float)[..., None] * jet_lever_arms(boom, pose)


def jet_acceleration_gain(params: TruckParams, pose: BoomPose,
                          inertias: tuple[float, float, float] | None = None) -> np.ndarray:
    """H (…, 3): body acceleration per newton of jet force [m/s²/N, rad/s²/N] (eq 30 done right).

    ``inertias`` = (m_b, I_θ, I_φ); default: :func:`truck_env.physics.plant.body_inertias` at the
    nominal pose.
    """
    if inertias is None:
        from .plant import body_inertias  # local import: plant imports nothing from here

        inertias = body_inertias(params)
    return jet_lever_arms(params.boom, pose) / np.asarray(inertias)


def jet_acceleration_gain_floats(params: TruckParams, pose: Sequence[float],
                                 inertias: Sequence[float]) -> list[float]:
    """:func:`jet_acceleration_gain` of one pose (δ, γ, α, β) [rad] on Python floats (the
    same values), ``inertias`` = (m_b, I_θ, I_φ)."""
    arms = jet_lever_arms_floats(params.boom, *pose)
    return [arms[0] / inertias[0], arms[1] / inertias[1], arms[2] / inertias[2]]


def nozzle_reaction_rule_lbf(nozzle_diameter_in: float, nozzle_pressure_psi: float) -> float:
    """Fire-service smooth-bore rule NR = 1.57·d²·NP [lbf] (d in inches, NP in psi)."""
    return 1.57 * nozzle_diameter_in**2 * nozzle_pressure_psi


def outlet_diameter_m(outlet_area_m2: float) -> float:
    """Diameter of a circular outlet of the given area [m]."""
    return math.sqrt(4.0 * outlet_area_m2 / math.pi)


def jet_velocity_m_s(flow_lps: float, outlet_area_m2: float) -> float:
    """Exit velocity u_e = Q/A_e [m/s]."""
    return flow_lps / LPS_PER_M3S / outlet_area_m2
