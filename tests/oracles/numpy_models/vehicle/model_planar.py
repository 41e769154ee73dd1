"""Horizontal-plane (surge, sway, yaw) reduction of the 6-DOF vehicle, for fast sweeps.

States x, y, psi, u, v, r; heave, roll and pitch stay at their initial values
(z = z0, phi = theta = 0, w = p = q = 0). With the body origin at the CG
(r_g = 0, so M is diagonal), neutral buoyancy (W = B) and the CB straight
above the CG, the horizontal plane is an invariant subspace of the 6-DOF
equations of ``model.py``: every term that would drive w, p or q vanishes
there, and what is left is (Fossen 2011, ch. 7, with M = diag)

    (m - Xudot) u' = X + m r v - k Yvdot r v_r - Xudot r v_c - D_u(u_r)
    (m - Yvdot) v' = Y - m r u + k Xudot r u_r + Yvdot r u_c - D_v(v_r)
    (Iz - Nrdot) r' = N + k (Yvdot - Xudot) u_r v_r - D_r(r)
    x' = cos psi u - sin psi v,  y' = sin psi u + cos psi v,  psi' = r

(k = munk_factor, [u_c v_c] the current in body axes, D the linear plus
quadratic damping). So for any motion that stays in the plane this block is
the 6-DOF vehicle, exactly; it ignores the fin forces Z, K, M and a vertical
current, which would take the motion out of the plane. Parameters that would
break the reduction (an offset CG, W != B, a CB not above the CG) are refused.
The fastest planar mode is slow, so the default substep is longer.
"""
import math
from pathlib import Path

import numpy as np

import fmus
from fmus.common.parameters import DEFAULT_SET, load_overlay

from .model import SPECS as FULL_SPECS
from .model import Vehicle

BLOCKS_DIR = Path(fmus.__file__).resolve().parent  # the live parameter files

OVERLAY_FILE = BLOCKS_DIR / "vehicle" / "parameters_planar.json"
SPECS = load_overlay(FULL_SPECS, OVERLAY_FILE)


class PlanarVehicle(Vehicle):
    """The vehicle in the horizontal plane; the same interface as :class:`Vehicle`."""

    specs = SPECS

    def __init__(self, parameter_set=DEFAULT_SET, **overrides):
        super().__init__(parameter_set, **overrides)
        p = self.params
        faults = [f"{name} = {p[name]!r} (must be 0)" for name in ("xg", "yg", "zg", "xb", "yb")
                  if p[name] != 0.0]
        if abs(self.W - self.B) > 1e-9 * self.W:
            faults.append(f"m = {p['m']!r} kg with volume = {p['volume']!r} m3: W = {self.W:.6g} N "
                          f"but B = {self.B:.6g} N (must be equal)")
        for name in ("phi0", "theta0", "w0", "p0", "q0"):
            if p[name] != 0.0:
                faults.append(f"{name} = {p[name]!r} (must be 0)")
        if faults:
            raise ValueError("the planar reduction is exact only in the horizontal plane of a neutral "
                             "vehicle with its CG at the origin and its CB above it: " + "; ".join(faults))
        self.m_u = p["m"] - p["Xudot"]
        self.m_v = p["m"] - p["Yvdot"]
        self.I_r = p["Iz"] - p["Nrdot"]

    def _rhs(self, x, tau, current):
        """The 12-state derivative with only the planar part non-zero (see the module docstring)."""
        p = self.params
        _, _, _, _, _, psi, u, v, _, _, _, r = x
        c, s = math.cos(psi), math.sin(psi)
        u_c = c * current[0] + s * current[1]
        v_c = -s * current[0] + c * current[1]
        u_r, v_r = u - u_c, v - v_c
        k = self.munk_factor
        damp_u = -(p["Xu"] + p["Xuu"] * abs(u_r)) * u_r
        damp_v = -(p["Yv"] + p["Yvv"] * abs(v_r)) * v_r
        damp_r = -(p["Nr"] + p["Nrr"] * abs(r)) * r
        m = p["m"]
        u_dot = (tau[0] + m * r * v - k * p["Yvdot"] * r * v_r - p["Xudot"] * r * v_c - damp_u) / self.m_u
        v_dot = (tau[1] - m * r * u + k * p["Xudot"] * r * u_r + p["Yvdot"] * r * u_c - damp_v) / self.m_v
        r_dot = (tau[5] + k * (p["Yvdot"] - p["Xudot"]) * u_r * v_r - damp_r) / self.I_r
        return [c * u - s * v, s * u + c * v, 0.0, 0.0, 0.0, r,
                u_dot, v_dot, 0.0, 0.0, 0.0, r_dot]

    def accelerations(self, eta, nu, tau, current_ned=np.zeros(3), R=None):
        """nu' (6,), SI: the planar accelerations, zero out of the plane."""
        return np.array(self._rhs(list(eta) + list(nu), list(tau), list(current_ned))[6:])

    def derivatives(self, state, tau, current_ned):
        return np.array(self._rhs(list(state), list(tau), list(current_ned)))
