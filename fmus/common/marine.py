"""Marine-craft matrix helpers after Fossen (2011), *Handbook of Marine Craft
Hydrodynamics and Motion Control*.

Names follow Fossen and PythonVehicleSimulator's ``gnc.py``. Everything runs on
the standard library (the FMUs carry no numpy): a vector is a tuple of floats, a
matrix a tuple of row tuples; any sequence is accepted as input (numpy arrays
too). SI units (m, rad, s, kg, N).
"""
import math

# cos(theta) below this is treated as the Euler-angle singularity (|theta| > 89.4 deg).
GIMBAL_LOCK_COS = 1e-2


class GimbalLockError(ValueError):
    """The Euler-angle kinematics are singular at theta = +-90 deg."""


# -- small linear algebra on tuples -------------------------------------------------
def mat_vec(matrix, vector):
    """matrix @ vector."""
    return tuple(sum(m * v for m, v in zip(row, vector)) for row in matrix)


def mat_mul(a, b):
    """a @ b."""
    columns = tuple(zip(*b))
    return tuple(tuple(sum(x * y for x, y in zip(row, column)) for column in columns) for row in a)


def mat_add(a, b, scale=1.0):
    """a + scale b, entrywise."""
    return tuple(tuple(x + scale * y for x, y in zip(ra, rb)) for ra, rb in zip(a, b))


def transpose(matrix):
    return tuple(zip(*matrix))


def diagonal(values):
    """The square matrix with ``values`` on its diagonal."""
    n = len(values)
    return tuple(tuple(float(values[i]) if i == j else 0.0 for j in range(n)) for i in range(n))


def zeros(rows, columns):
    return tuple((0.0,) * columns for _ in range(rows))


def blocks(top_left, top_right, bottom_left, bottom_right):
    """The matrix [[A, B], [C, D]] from four blocks."""
    return (tuple(tuple(a) + tuple(b) for a, b in zip(top_left, top_right))
            + tuple(tuple(c) + tuple(d) for c, d in zip(bottom_left, bottom_right)))


def inverse(matrix):
    """The inverse of a non-singular square matrix: Gauss-Jordan elimination with partial
    pivoting (ValueError if a pivot vanishes)."""
    n = len(matrix)
    rows = [[float(x) for x in row] + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(matrix)]
    for column in range(n):
        pivot = max(range(column, n), key=lambda i: abs(rows[i][column]))
        if rows[pivot][column] == 0.0:
            raise ValueError("the matrix is singular: it has no inverse")
        rows[column], rows[pivot] = rows[pivot], rows[column]
        lead = rows[column]
        scale = 1.0 / lead[column]
        lead[:] = [x * scale for x in lead]
        lead[column] = 1.0
        for i in range(n):
            factor = rows[i][column]
            if i != column and factor != 0.0:
                rows[i] = [x - factor * y for x, y in zip(rows[i], lead)]
    return tuple(tuple(row[n:]) for row in rows)


def cross(a, b):
    """a x b for 3-vectors."""
    return (a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0])


# -- Fossen's matrices ----------------------------------------------------------------
def skew(a):
    """Skew-symmetric matrix S(a) with S(a) b = a x b (Fossen 2011, eq. 2.10)."""
    return ((0.0, -a[2], a[1]),
            (a[2], 0.0, -a[0]),
            (-a[1], a[0], 0.0))


def rotation_body_to_ned(phi, theta, psi):
    """R_b^n = Rz(psi) Ry(theta) Rx(phi) (Fossen 2011, eq. 2.18)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    return ((cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth),
            (spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi),
            (-sth, cth * sphi, cth * cphi))


def euler_rate_matrix(phi, theta):
    """T(Theta) mapping body rates [p q r] to Euler-angle rates (Fossen 2011, eq. 2.29).

    Raises GimbalLockError when cos(theta) < GIMBAL_LOCK_COS: the Euler-angle
    representation cannot continue through the vertical.
    """
    cth = math.cos(theta)
    if abs(cth) < GIMBAL_LOCK_COS:
        raise GimbalLockError(
            f"pitch theta = {math.degrees(theta):.2f} deg is too close to +-90 deg: "
            "the Euler-angle kinematics eta' = J(eta) nu are singular there")
    cphi, sphi = math.cos(phi), math.sin(phi)
    tth = math.tan(theta)
    return ((1.0, sphi * tth, cphi * tth),
            (0.0, cphi, -sphi),
            (0.0, sphi / cth, cphi / cth))


def rigid_body_mass_matrix(m, inertia_origin, r_g):
    """M_RB about the body origin for a CG at r_g (Fossen 2011, eq. 3.44)."""
    S = skew(r_g)
    return blocks(diagonal((m, m, m)), tuple(tuple(-m * x for x in row) for row in S),
                  tuple(tuple(m * x for x in row) for row in S), inertia_origin)


def _momenta(M, nu):
    """(a, b) = (M11 nu1 + M12 nu2, M21 nu1 + M22 nu2) of a symmetrised 6x6 M."""
    M = tuple(tuple(0.5 * (x + y) for x, y in zip(row, column)) for row, column in zip(M, transpose(M)))
    momentum = mat_vec(M, nu)
    return momentum[:3], momentum[3:]


def coriolis_from_mass_matrix(M, nu):
    """C(nu) from any symmetric 6x6 mass matrix (Fossen 2011, Thm. 3.2).

    The result is skew-symmetric, so nu^T C(nu) nu = 0: C does no work.
    """
    a, b = _momenta(M, nu)
    minus_sa = tuple(tuple(-x for x in row) for row in skew(a))
    minus_sb = tuple(tuple(-x for x in row) for row in skew(b))
    return blocks(zeros(3, 3), minus_sa, minus_sa, minus_sb)


def coriolis_force(M, nu, linear_block_scale=1.0):
    """C(nu) nu for the C of :func:`coriolis_from_mass_matrix`, without forming C.

    With a = M11 nu1 + M12 nu2 and b = M21 nu1 + M22 nu2 (nu1 = [u v w],
    nu2 = [p q r]): C(nu) nu = [nu2 x a, nu1 x a + nu2 x b]. The two terms in
    a (the blocks C12, C21) are scaled by ``linear_block_scale``, which keeps
    nu^T C nu = 0 for any scale.
    """
    M = tuple(tuple(row) for row in M)
    nu1, nu2 = tuple(nu[:3]), tuple(nu[3:])
    a = tuple(x + y for x, y in zip(mat_vec([row[:3] for row in M[:3]], nu1), mat_vec([row[3:] for row in M[:3]], nu2)))
    b = tuple(x + y for x, y in zip(mat_vec([row[:3] for row in M[3:]], nu1), mat_vec([row[3:] for row in M[3:]], nu2)))
    force = tuple(x * linear_block_scale for x in cross(nu2, a))
    moment = tuple(x * linear_block_scale + y for x, y in zip(cross(nu1, a), cross(nu2, b)))
    return force + moment


def restoring_forces(eta, W, B, r_g, r_b):
    """g(eta) for a submerged body (Fossen 2011, eq. 4.6), weight W and buoyancy B in N."""
    phi, theta = eta[3], eta[4]
    sth, cth = math.sin(theta), math.cos(theta)
    sphi, cphi = math.sin(phi), math.cos(phi)
    xg, yg, zg = r_g
    xb, yb, zb = r_b
    return ((W - B) * sth,
            -(W - B) * cth * sphi,
            -(W - B) * cth * cphi,
            -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi,
            (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi,
            -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth)


def gravity_in_body(phi, theta, g):
    """Gravity acceleration [0 0 g] (NED) expressed in body axes, m/s^2."""
    return (g * -math.sin(theta), g * (math.cos(theta) * math.sin(phi)), g * (math.cos(theta) * math.cos(phi)))
