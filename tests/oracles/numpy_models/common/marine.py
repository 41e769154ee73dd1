"""Marine-craft matrix helpers after Fossen (2011), *Handbook of Marine Craft
Hydrodynamics and Motion Control*.

Names follow Fossen and PythonVehicleSimulator's ``gnc.py``; every function
works on plain numpy arrays in SI units (m, rad, s, kg, N).
"""
import numpy as np

# cos(theta) below this is treated as the Euler-angle singularity (|theta| > 89.4 deg).
GIMBAL_LOCK_COS = 1e-2


class GimbalLockError(ValueError):
    """The Euler-angle kinematics are singular at theta = +-90 deg."""


def skew(a):
    """Skew-symmetric matrix S(a) with S(a) b = a x b (Fossen 2011, eq. 2.10)."""
    return np.array([[0.0, -a[2], a[1]],
                     [a[2], 0.0, -a[0]],
                     [-a[1], a[0], 0.0]])


def rotation_body_to_ned(phi, theta, psi):
    """R_b^n = Rz(psi) Ry(theta) Rx(phi) (Fossen 2011, eq. 2.18)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    return np.array([
        [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
        [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
        [-sth, cth * sphi, cth * cphi]])


def euler_rate_matrix(phi, theta):
    """T(Theta) mapping body rates [p q r] to Euler-angle rates (Fossen 2011, eq. 2.29).

    Raises GimbalLockError when cos(theta) < GIMBAL_LOCK_COS: the Euler-angle
    representation cannot continue through the vertical.
    """
    cth = np.cos(theta)
    if abs(cth) < GIMBAL_LOCK_COS:
        raise GimbalLockError(
            f"pitch theta = {np.degrees(theta):.2f} deg is too close to +-90 deg: "
            "the Euler-angle kinematics eta' = J(eta) nu are singular there")
    cphi, sphi = np.cos(phi), np.sin(phi)
    tth = np.tan(theta)
    return np.array([[1.0, sphi * tth, cphi * tth],
                     [0.0, cphi, -sphi],
                     [0.0, sphi / cth, cphi / cth]])


def rigid_body_mass_matrix(m, inertia_origin, r_g):
    """M_RB about the body origin for a CG at r_g (Fossen 2011, eq. 3.44)."""
    S = skew(r_g)
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S
    M[3:, :3] = m * S
    M[3:, 3:] = inertia_origin
    return M


def coriolis_from_mass_matrix(M, nu):
    """C(nu) from any symmetric 6x6 mass matrix (Fossen 2011, Thm. 3.2).

    The result is skew-symmetric, so nu^T C(nu) nu = 0: C does no work.
    """
    M = 0.5 * (M + M.T)
    nu1, nu2 = nu[:3], nu[3:]
    a = M[:3, :3] @ nu1 + M[:3, 3:] @ nu2
    b = M[3:, :3] @ nu1 + M[3:, 3:] @ nu2
    C = np.zeros((6, 6))
    C[:3, 3:] = -skew(a)
    C[3:, :3] = -skew(a)
    C[3:, 3:] = -skew(b)
    return C


def cross(a, b):
    """a x b for 3-vectors (numpy's cross is ~10x slower on this size)."""
    return np.array([a[1] * b[2] - a[2] * b[1],
                     a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def coriolis_force(M, nu, linear_block_scale=1.0):
    """C(nu) nu for the C of :func:`coriolis_from_mass_matrix`, without forming C.

    With a = M11 nu1 + M12 nu2 and b = M21 nu1 + M22 nu2 (nu1 = [u v w],
    nu2 = [p q r]): C(nu) nu = [nu2 x a, nu1 x a + nu2 x b]. The two terms in
    a (the blocks C12, C21) are scaled by ``linear_block_scale``, which keeps
    nu^T C nu = 0 for any scale.
    """
    nu1, nu2 = nu[:3], nu[3:]
    a = M[:3, :3] @ nu1 + M[:3, 3:] @ nu2
    b = M[3:, :3] @ nu1 + M[3:, 3:] @ nu2
    force = cross(nu2, a) * linear_block_scale
    moment = cross(nu1, a) * linear_block_scale + cross(nu2, b)
    return np.concatenate([force, moment])


def restoring_forces(eta, W, B, r_g, r_b):
    """g(eta) for a submerged body (Fossen 2011, eq. 4.6), weight W and buoyancy B in N."""
    phi, theta = eta[3], eta[4]
    sth, cth = np.sin(theta), np.cos(theta)
    sphi, cphi = np.sin(phi), np.cos(phi)
    xg, yg, zg = r_g
    xb, yb, zb = r_b
    return np.array([
        (W - B) * sth,
        -(W - B) * cth * sphi,
        -(W - B) * cth * cphi,
        -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi,
        (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi,
        -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth])


def gravity_in_body(phi, theta, g):
    """Gravity acceleration [0 0 g] (NED) expressed in body axes, m/s^2."""
    return g * np.array([-np.sin(theta), np.cos(theta) * np.sin(phi),
                         np.cos(theta) * np.cos(phi)])
