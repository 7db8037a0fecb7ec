"""The mechanisms of `mechanisms.py` written by hand in minimal coordinates, for scipy's `solve_ivp`.

Each `HandModel` is an explicit ODE z' = f(t, z) in the fewest coordinates the mechanism
has (one angle for a one-degree-of-freedom linkage), derived by hand from Lagrange's
equations, and an `observe(t, z)` that returns the variables the `.mph` model is compared
on. They serve twice: solved at rtol 1e-13 they are the independent reference solutions
(where the IVP Test Set publishes none), and solved at ordinary tolerances they are the
hand-written programs our compiled models are timed against.

- Pendulum: theta'' = -(g/L) sin(theta) (Hairer & Wanner II, sec. VII.1).
- Linkages (slider-crank, four-bar, double four-bar), coasting without gravity: with the
  kinetic energy T = M(theta) theta'^2 / 2, Lagrange's equation is
  M(theta) theta'' + M'(theta) theta'^2 / 2 = 0. The positions are closed-form (circle
  intersections), M from the velocity kinematics, and M' by the complex step
  M'(theta) = Im M(theta + i h) / h (Squire & Trapp 1998), exact to rounding.
- Car axis: the generalized coordinates (s, psi) of the left point r_l = s n(t) on the
  moving line n(t) = (-yb, xb)/L and of the right point r_r = r_l + L (cos psi, sin psi);
  d'Alembert's principle sum_i J_i^T (m r_i'' - F_i) = 0 with J_i = dr_i/d(s, psi).
- Andrews' squeezer: the crank angle beta; the six other angles solve the loop equations
  g(q) = 0 (Newton, warm started), q' = N beta' with G N = 0, N_beta = 1, and the equation
  of motion projected on N: (N^T M N) beta'' = N^T (f - M a_c), G a_c = -(G' q') q',
  (generalized coordinate partitioning; Wehage & Haug 1982).
- Transistor amplifier (not a mechanism; index 1): the five capacitor voltages, the node
  voltages from the three cut-set equations by scalar Newton.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

COMPLEX_STEP = 1e-30  # step of the complex-step derivative: no cancellation, so any tiny h is exact


@dataclass(frozen=True)
class HandModel:
    """z' = rhs(t, z) from z0 at t0; `observe(t, z)` gives the compared variables in `names` order."""

    rhs: Callable[[float, np.ndarray], np.ndarray]
    z0: np.ndarray
    observe: Callable[[float, np.ndarray], np.ndarray]
    stiff: bool = False
    """Whether the ODE is stiff (then the implicit methods of scipy are the candidates)."""


# ---- pendulum ------------------------------------------------------------------------------------
def pendulum(theta0: float, omega0: float, L: float = 1.0, g: float = 9.81) -> HandModel:
    """theta'' = -(g/L) sin(theta); observes x, y, vx, vy."""

    def rhs(t, z):
        return np.array([z[1], -g / L * np.sin(z[0])])

    def observe(t, z):
        theta, omega = z
        return np.array([L * np.sin(theta), -L * np.cos(theta), L * omega * np.cos(theta),
                         L * omega * np.sin(theta)])

    return HandModel(rhs, np.array([theta0, omega0]), observe)


# ---- one-degree-of-freedom linkages --------------------------------------------------------------
def lagrange_coasting(mass: Callable[[complex], complex], theta0: float, omega0: float,
                      observe: Callable[[float, np.ndarray], np.ndarray]) -> HandModel:
    """theta'' = -M'(theta) theta'^2 / (2 M(theta)), M' by the complex step."""

    def rhs(t, z):
        theta, omega = z
        m = mass(theta).real
        dm = mass(theta + 1j * COMPLEX_STEP).imag / COMPLEX_STEP
        return np.array([omega, -0.5 * dm * omega * omega / m])

    return HandModel(rhs, np.array([theta0, omega0]), observe)


def circle_intersection(p, rp, q, rq):
    """The intersection of the circles (p, rp) and (q, rq) on the left of p -> q (complex-safe)."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    dist = np.sqrt(dx * dx + dy * dy)
    along = (rp * rp - rq * rq + dist * dist) / (2 * dist)
    height = np.sqrt(rp * rp - along * along)
    return (p[0] + (along * dx - height * dy) / dist, p[1] + (along * dy + height * dx) / dist)


def joint_velocity(p, dp, q, dq, c):
    """dC/dtheta of the joint C on |C - p| = const and |C - q| = const, from (C - p).(C' - p') = 0
    and (C - q).(C' - q') = 0 (Cramer's rule, complex-safe)."""
    a11, a12 = c[0] - p[0], c[1] - p[1]
    a21, a22 = c[0] - q[0], c[1] - q[1]
    b1 = a11 * dp[0] + a12 * dp[1]
    b2 = a21 * dq[0] + a22 * dq[1]
    det = a11 * a22 - a12 * a21
    return ((b1 * a22 - a12 * b2) / det, (a11 * b2 - b1 * a21) / det)


def angular_rate(p, dp, q, dq, length):
    """d/dtheta of the angle of q - p (|q - p| = length)."""
    ux, uy = q[0] - p[0], q[1] - p[1]
    return (ux * (dq[1] - dp[1]) - uy * (dq[0] - dp[0])) / (length * length)


def bar_energy(m, inertia, p, dp, q, dq, rate):
    """2 T / theta'^2 of a bar from p to q with its mass at the middle."""
    vx, vy = (dp[0] + dq[0]) / 2, (dp[1] + dq[1]) / 2
    return m * (vx * vx + vy * vy) + inertia * rate * rate


FOUR_BAR = {"a": 0.2, "b": 0.5, "c": 0.45, "d": 0.55, "m": (0.2, 0.5, 0.45), "I": (1e-3, 1e-2, 8e-3)}
"""models/mechanical/FourBar.mph: crank AB, coupler BC, rocker CD, ground AD; masses and inertias."""


def four_bar_loop(theta):
    """Positions B, C and their theta-derivatives of the four-bar (A at 0, D at (d, 0))."""
    a, b, c, d = (FOUR_BAR[k] for k in "abcd")
    B = (a * np.cos(theta), a * np.sin(theta))
    dB = (-a * np.sin(theta), a * np.cos(theta))
    D = (d, 0.0)
    C = circle_intersection(B, b, D, c)
    dC = joint_velocity(B, dB, D, (0.0, 0.0), C)
    return B, dB, C, dC


def four_bar_mass(theta):
    """M(theta) of the four-bar: crank, coupler and rocker bars."""
    (m1, m2, m3), (i1, i2, i3) = FOUR_BAR["m"], FOUR_BAR["I"]
    B, dB, C, dC = four_bar_loop(theta)
    origin, D = (0.0, 0.0), (FOUR_BAR["d"], 0.0)
    crank = bar_energy(m1, i1, origin, origin, B, dB, 1.0)
    coupler = bar_energy(m2, i2, B, dB, C, dC, angular_rate(B, dB, C, dC, FOUR_BAR["b"]))
    rocker = bar_energy(m3, i3, C, dC, D, origin, angular_rate(C, dC, D, origin, FOUR_BAR["c"]))
    return crank + coupler + rocker


def four_bar() -> HandModel:
    """FourBar.mph: the crank at 90 degrees spun at 2 pi rad/s; observes the crank angle and speed
    and the joint C."""

    def observe(t, z):
        _, _, C, _ = four_bar_loop(z[0])
        return np.array([z[0], z[1], C[0], C[1]])

    return lagrange_coasting(four_bar_mass, np.pi / 2, 2 * np.pi, observe)


SECOND_LOOP = {"e": 0.2, "b2": 0.3, "c2": 0.3, "G": (1.0, -0.3), "m": (0.2, 0.3, 0.3), "I": (1e-3, 3e-3, 3e-3)}
"""models/mechanical/DoubleFourBar.mph: rocker extension DE, coupler EF, rocker FG, pivot G."""


def second_loop(theta):
    """Positions E, F and their theta-derivatives of the double four-bar's second loop."""
    _, _, C, dC = four_bar_loop(theta)
    d, c, e = FOUR_BAR["d"], FOUR_BAR["c"], SECOND_LOOP["e"]
    # E continues the rocker C -> D by e beyond D
    E = (d + (d - C[0]) * e / c, -C[1] * e / c)
    dE = (-dC[0] * e / c, -dC[1] * e / c)
    F = circle_intersection(E, SECOND_LOOP["b2"], SECOND_LOOP["G"], SECOND_LOOP["c2"])
    dF = joint_velocity(E, dE, SECOND_LOOP["G"], (0.0, 0.0), F)
    return E, dE, F, dF


def double_four_bar_mass(theta):
    """M(theta) of the double four-bar: the four-bar's, the rocker extension, the second loop's bars."""
    (m_ext, m_cpl, m_rck), (i_ext, i_cpl, i_rck) = SECOND_LOOP["m"], SECOND_LOOP["I"]
    _, _, C, dC = four_bar_loop(theta)
    E, dE, F, dF = second_loop(theta)
    D, G, still = (FOUR_BAR["d"], 0.0), SECOND_LOOP["G"], (0.0, 0.0)
    extension = bar_energy(m_ext, i_ext, D, still, E, dE, angular_rate(C, dC, D, still, FOUR_BAR["c"]))
    coupler = bar_energy(m_cpl, i_cpl, E, dE, F, dF, angular_rate(E, dE, F, dF, SECOND_LOOP["b2"]))
    rocker = bar_energy(m_rck, i_rck, F, dF, G, still, angular_rate(F, dF, G, still, SECOND_LOOP["c2"]))
    return four_bar_mass(theta) + extension + coupler + rocker


def double_four_bar() -> HandModel:
    """DoubleFourBar.mph; observes the crank angle and speed and the joints C and F."""

    def observe(t, z):
        _, _, C, _ = four_bar_loop(z[0])
        _, _, F, _ = second_loop(z[0])
        return np.array([z[0], z[1], C[0], C[1], F[0], F[1]])

    return lagrange_coasting(double_four_bar_mass, np.pi / 2, 2 * np.pi, observe)


SLIDER_CRANK = {"a": 0.1, "b": 0.3, "m": (0.5, 0.3, 0.5), "I": (1e-3, 3e-3)}
"""models/mechanical/SliderCrank.mph: crank, connecting rod, piston (which does not rotate)."""


def slider_crank_mass(theta):
    """M(theta): crank and rod bars with their masses at the middle, the piston at C = (x, 0)."""
    a, b = SLIDER_CRANK["a"], SLIDER_CRANK["b"]
    (m_crank, m_rod, m_piston), (i_crank, i_rod) = SLIDER_CRANK["m"], SLIDER_CRANK["I"]
    B = (a * np.cos(theta), a * np.sin(theta))
    dB = (-a * np.sin(theta), a * np.cos(theta))
    x = a * np.cos(theta) + np.sqrt(b * b - B[1] * B[1])
    dx = dB[0] - B[1] * dB[1] / (x - B[0])  # from (x - Bx)^2 + By^2 = b^2
    C, dC = (x, 0.0), (dx, 0.0)
    origin = (0.0, 0.0)
    crank = bar_energy(m_crank, i_crank, origin, origin, B, dB, 1.0)
    rod = bar_energy(m_rod, i_rod, B, dB, C, dC, angular_rate(B, dB, C, dC, b))
    return crank + rod + m_piston * dx * dx


def slider_crank() -> HandModel:
    """SliderCrank.mph: the crank at 45 degrees with 10 rad/s; observes the crank angle and speed and
    the slider position."""

    def observe(t, z):
        a, b = SLIDER_CRANK["a"], SLIDER_CRANK["b"]
        x = a * np.cos(z[0]) + np.sqrt(b * b - (a * np.sin(z[0])) ** 2)
        return np.array([z[0], z[1], x])

    return lagrange_coasting(slider_crank_mass, np.pi / 4, 10.0, observe)


# ---- car axis ------------------------------------------------------------------------------------
CAR_AXIS = {"eps": 1e-2, "M": 10.0, "L": 1.0, "L0": 0.5, "r": 0.1, "w": 10.0, "g": 1.0}
"""The IVP Test Set's parameters (caraxis.f)."""


def road(t):
    """(xb, yb) and their first and second time derivatives."""
    r, w, L = CAR_AXIS["r"], CAR_AXIS["w"], CAR_AXIS["L"]
    yb, dyb, ddyb = r * np.sin(w * t), r * w * np.cos(w * t), -r * w * w * np.sin(w * t)
    xb = np.sqrt(L * L - yb * yb)
    dxb = -yb * dyb / xb
    ddxb = -(dyb * dyb + yb * ddyb + dxb * dxb) / xb  # from xb^2 + yb^2 = L^2 twice differentiated
    return np.array([xb, yb]), np.array([dxb, dyb]), np.array([ddxb, ddyb])


def car_axis_points(t, z):
    """(r_l, r_r, v_l, v_r, n, n', n'', u, u_perp) for z = (s, psi, s', psi')."""
    L = CAR_AXIS["L"]
    s, psi, ds, dpsi = z
    b, db, ddb = road(t)
    n, dn, ddn = (np.array([-v[1], v[0]]) / L for v in (b, db, ddb))
    u, u_perp = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
    r_l, v_l = s * n, ds * n + s * dn
    return r_l, r_l + L * u, v_l, v_l + L * dpsi * u_perp, n, dn, ddn, u, u_perp


def car_axis_rhs(t, z):
    """d'Alembert in (s, psi): the 2 x 2 mass matrix and the generalized forces (module docstring)."""
    p = CAR_AXIS
    k, L, L0 = p["M"] * p["eps"] ** 2 / 2, p["L"], p["L0"]
    s, psi, ds, dpsi = z
    r_l, r_r, _, _, n, dn, ddn, u, u_perp = car_axis_points(t, z)
    b, _, _ = road(t)
    gravity = np.array([0.0, -k * p["g"]])
    f_l = (L0 - np.linalg.norm(r_l)) / np.linalg.norm(r_l) * r_l + gravity
    f_r = (L0 - np.linalg.norm(r_r - b)) / np.linalg.norm(r_r - b) * (r_r - b) + gravity
    c_l = 2 * ds * dn + s * ddn  # r_l'' = s'' n + c_l
    c_r = c_l - L * dpsi * dpsi * u  # r_r'' = s'' n + psi'' L u_perp + c_r
    mass = np.array([[2 * k, k * L * n @ u_perp], [k * L * n @ u_perp, k * L * L]])
    force = np.array([n @ (f_l + f_r) - k * n @ (c_l + c_r), L * u_perp @ (f_r - k * c_r)])
    acc = np.linalg.solve(mass, force)
    return np.array([ds, dpsi, acc[0], acc[1]])


def car_axis() -> HandModel:
    """The car axis from the test set's start (s = L0, psi = 0 at rest); observes xl, yl, xr, yr,
    ul, vl, ur, vr."""

    def observe(t, z):
        r_l, r_r, v_l, v_r, *_ = car_axis_points(t, z)
        return np.concatenate([r_l, r_r, v_l, v_r])

    return HandModel(car_axis_rhs, np.array([CAR_AXIS["L0"], 0.0, 0.0, 0.0]), observe)


# ---- Andrews' squeezer ---------------------------------------------------------------------------
ANDREWS = {"m1": .04325, "m2": .00365, "m3": .02373, "m4": .00706, "m5": .07050, "m6": .00706, "m7": .05498,
           "xa": -.06934, "ya": -.00227, "xb": -0.03635, "yb": .03273, "xc": .014, "yc": .072, "c0": 4530.0,
           "i1": 2.194e-6, "i2": 4.410e-7, "i3": 5.255e-6, "i4": 5.667e-7, "i5": 1.169e-5, "i6": 5.667e-7,
           "i7": 1.912e-5, "d": 28e-3, "da": 115e-4, "e": 2e-2, "ea": 1421e-5, "rr": 7e-3, "ra": 92e-5,
           "l0": 7785e-5, "ss": 35e-3, "sa": 1874e-5, "sb": 1043e-5, "sc": 18e-3, "sd": 2e-2, "ta": 2308e-5,
           "tb": 916e-5, "u": 4e-2, "ua": 1228e-5, "ub": 449e-5, "zf": 2e-2, "zt": 4e-2, "fa": 1421e-5,
           "mom": 33e-3}
"""The IVP Test Set's parameters (andrews.f)."""

ANDREWS_Q0 = np.array([-0.0617138900142764496358948458001, 0.0, 0.455279819163070380255912382449,
                       0.222668390165885884674473185609, 0.487364979543842550225598953530,
                       -0.222668390165885884674473185609, 1.23054744454982119249735015568])
"""The test set's consistent start angles (beta, theta, gamma, phi, delta, omega, epsilon), at rest."""


def _andrews_constraints():
    """The rows of g(q) as (terms, constant), a term (coefficient, 'cos' | 'sin', angles summed)."""
    p = ANDREWS
    crank_x = [(p["rr"], "cos", (0,)), (-p["d"], "cos", (0, 1))]
    crank_y = [(p["rr"], "sin", (0,)), (-p["d"], "sin", (0, 1))]
    return [(crank_x + [(-p["ss"], "sin", (2,))], -p["xb"]),
            (crank_y + [(p["ss"], "cos", (2,))], -p["yb"]),
            (crank_x + [(-p["e"], "sin", (3, 4)), (-p["zt"], "cos", (4,))], -p["xa"]),
            (crank_y + [(p["e"], "cos", (3, 4)), (-p["zt"], "sin", (4,))], -p["ya"]),
            (crank_x + [(-p["zf"], "cos", (5, 6)), (-p["u"], "sin", (6,))], -p["xa"]),
            (crank_y + [(-p["zf"], "sin", (5, 6)), (p["u"], "cos", (6,))], -p["ya"])]


def _constraint_tables():
    """The terms of g as arrays: row of g, coefficient, cosine or not, and the 0/1 matrix S that
    sums each term's angles (phi_term = S q)."""
    rows, coefs, cosines, sums, constants = [], [], [], [], []
    for k, (terms, constant) in enumerate(_andrews_constraints()):
        constants.append(constant)
        for coef, kind, angles in terms:
            rows.append(k)
            coefs.append(coef)
            cosines.append(kind == "cos")
            sums.append(np.isin(np.arange(7), angles).astype(float))
    return np.array(rows), np.array(coefs), np.array(cosines), np.array(sums), np.array(constants)


G_ROWS, G_COEFS, G_COSINES, G_SUMS, G_CONSTANTS = _constraint_tables()
G_ROW_MATRIX = np.eye(6)[G_ROWS].T  # (6, terms): adds the terms of each row


def andrews_constraints(q, dq):
    """g(q), G = dg/dq and the convective term (d/dt G) q' (the part of g'' without q''):
    each term c cos(phi) contributes -c sin(phi) to dg/dphi and -c cos(phi) phi'^2 to g''."""
    phi, dphi = G_SUMS @ q, G_SUMS @ dq
    cos, sin = np.cos(phi), np.sin(phi)
    value = G_COEFS * np.where(G_COSINES, cos, sin)
    slope = G_COEFS * np.where(G_COSINES, -sin, cos)
    g = G_ROW_MATRIX @ value + G_CONSTANTS
    G = G_ROW_MATRIX @ (slope[:, None] * G_SUMS)
    return g, G, -(G_ROW_MATRIX @ (value * dphi * dphi))


def andrews_mass(q):
    """The 7 x 7 mass matrix M(q) of the test set."""
    p = ANDREWS
    m = np.zeros((7, 7))
    cth, sph, som = np.cos(q[1]), np.sin(q[3]), np.sin(q[5])
    eea, zfa = p["e"] - p["ea"], p["zf"] - p["fa"]
    m[0, 0] = p["m1"] * p["ra"] ** 2 + p["m2"] * (p["rr"] ** 2 - 2 * p["da"] * p["rr"] * cth + p["da"] ** 2) \
        + p["i1"] + p["i2"]
    m[1, 0] = m[0, 1] = p["m2"] * (p["da"] ** 2 - p["da"] * p["rr"] * cth) + p["i2"]
    m[1, 1] = p["m2"] * p["da"] ** 2 + p["i2"]
    m[2, 2] = p["m3"] * (p["sa"] ** 2 + p["sb"] ** 2) + p["i3"]
    m[3, 3] = p["m4"] * eea ** 2 + p["i4"]
    m[4, 3] = m[3, 4] = p["m4"] * (eea ** 2 + p["zt"] * eea * sph) + p["i4"]
    m[4, 4] = p["m4"] * (p["zt"] ** 2 + 2 * p["zt"] * eea * sph + eea ** 2) + p["m5"] * (p["ta"] ** 2 + p["tb"] ** 2) \
        + p["i4"] + p["i5"]
    m[5, 5] = p["m6"] * zfa ** 2 + p["i6"]
    m[6, 5] = m[5, 6] = p["m6"] * (zfa ** 2 - p["u"] * zfa * som) + p["i6"]
    m[6, 6] = p["m6"] * (zfa ** 2 - 2 * p["u"] * zfa * som + p["u"] ** 2) + p["m7"] * (p["ua"] ** 2 + p["ub"] ** 2) \
        + p["i6"] + p["i7"]
    return m


def andrews_forces(q, dq):
    """The applied and velocity-dependent forces f(q, q') of the test set."""
    p = ANDREWS
    sga, cga = np.sin(q[2]), np.cos(q[2])
    xd = p["sd"] * cga + p["sc"] * sga + p["xb"]
    yd = p["sd"] * sga - p["sc"] * cga + p["yb"]
    length = np.hypot(xd - p["xc"], yd - p["yc"])
    spring = -p["c0"] * (length - p["l0"]) / length
    fx, fy = spring * (xd - p["xc"]), spring * (yd - p["yc"])
    m2dr, m4ze, m6uz = p["m2"] * p["da"] * p["rr"], p["m4"] * p["zt"] * (p["e"] - p["ea"]), \
        p["m6"] * p["u"] * (p["zf"] - p["fa"])
    bep, thp, php, dep, omp, epp = dq[0], dq[1], dq[3], dq[4], dq[5], dq[6]
    return np.array([p["mom"] - m2dr * thp * (thp + 2 * bep) * np.sin(q[1]),
                     m2dr * bep ** 2 * np.sin(q[1]),
                     fx * (p["sc"] * cga - p["sd"] * sga) + fy * (p["sd"] * cga + p["sc"] * sga),
                     m4ze * dep ** 2 * np.cos(q[3]),
                     -m4ze * php * (php + 2 * dep) * np.cos(q[3]),
                     -m6uz * epp ** 2 * np.cos(q[5]),
                     m6uz * omp * (omp + 2 * epp) * np.cos(q[5])])


class AndrewsKinematics:
    """The dependent angles of a crank angle beta by Newton on g(q) = 0, warm started at the last ones."""

    def __init__(self):
        self.last = ANDREWS_Q0.copy()

    def angles(self, beta: float) -> np.ndarray:
        q = self.last.copy()
        q[0] = beta
        for _ in range(30):
            g, G, _ = andrews_constraints(q, np.zeros(7))
            step = np.linalg.solve(G[:, 1:], -g)
            q[1:] += step
            if np.max(np.abs(step)) <= 1e-15 * (1 + np.max(np.abs(q))):
                break
        self.last = q
        return q

    def state(self, beta: float, dbeta: float):
        """(q, q', G, the null direction N of G with N_beta = 1)."""
        q = self.angles(beta)
        _, G, _ = andrews_constraints(q, np.zeros(7))
        null = np.concatenate([[1.0], np.linalg.solve(G[:, 1:], -G[:, 0])])
        return q, dbeta * null, G, null


def andrews() -> HandModel:
    """Andrews' squeezer in the crank angle beta; observes the seven angles and their speeds."""
    kinematics = AndrewsKinematics()

    def rhs(t, z):
        q, dq, G, null = kinematics.state(z[0], z[1])
        _, _, conv = andrews_constraints(q, dq)
        accel_c = np.concatenate([[0.0], np.linalg.solve(G[:, 1:], -conv)])
        mass = andrews_mass(q)
        ddbeta = null @ (andrews_forces(q, dq) - mass @ accel_c) / (null @ mass @ null)
        return np.array([z[1], ddbeta])

    def observe(t, z):
        q, dq, _, _ = kinematics.state(z[0], z[1])
        return np.concatenate([q, dq])

    return HandModel(rhs, np.array([ANDREWS_Q0[0], 0.0]), observe)


# ---- transistor amplifier ------------------------------------------------------------------------
TRANSISTOR = {"ub": 6.0, "uf": 0.026, "alpha": 0.99, "beta": 1e-6, "r0": 1000.0, "r": 9000.0,
              "c": (1e-6, 2e-6, 3e-6, 4e-6, 5e-6)}
"""The IVP Test Set's parameters (transamp.f); all of R1 ... R9 are 9 kOhm."""


def emitter_current(vbe):
    """beta (exp(vbe/Uf) - 1) and its derivative."""
    p = TRANSISTOR
    grow = p["beta"] * np.exp(vbe / p["uf"])
    return grow - p["beta"], grow / p["uf"]


def monotone_root(fun, x: float) -> float:
    """The root of an increasing fun(x) -> (value, slope) by Newton from x, to rounding."""
    for _ in range(60):
        value, slope = fun(x)
        step = value / slope
        x -= step
        if abs(step) <= 4e-16 * (1.0 + abs(x)):
            break
    return x


def transistor_nodes(t, z, guess):
    """The node voltages U1 ... U8 from the capacitor voltages z (cut sets of C1, C3, C5)."""
    p = TRANSISTOR
    ub, r0, r, alpha = p["ub"], p["r0"], p["r"], p["alpha"]
    ue = 0.1 * np.sin(200 * np.pi * t)
    v1, u3, v3, u6, v5 = z

    def cut1(u1):  # currents leaving the nodes 1 and 2 (C1's cut set), as a function of U1
        f, df = emitter_current(u1 - v1 - u3)
        return ((u1 - ue) / r0 + (u1 - v1) / r + (u1 - v1 - ub) / r + (1 - alpha) * f,
                1 / r0 + 2 / r + (1 - alpha) * df)

    u1 = monotone_root(cut1, guess[0])
    f1, _ = emitter_current(u1 - v1 - u3)

    def cut3(u4):  # nodes 4 and 5 (C3's cut set)
        f, df = emitter_current(u4 - v3 - u6)
        return ((u4 - ub) / r + alpha * f1 + (u4 - v3) / r + (u4 - v3 - ub) / r + (1 - alpha) * f,
                3 / r + (1 - alpha) * df)

    u4 = monotone_root(cut3, guess[3])
    f2, _ = emitter_current(u4 - v3 - u6)
    u7 = (ub / r - alpha * f2 + v5 / r) / (2 / r)  # nodes 7 and 8 (C5's cut set), linear
    return np.array([u1, u1 - v1, u3, u4, u4 - v3, u6, u7, u7 - v5]), f1, f2


def transistor() -> HandModel:
    """The amplifier from the test set's start; observes U1 ... U8."""
    p = TRANSISTOR
    held = {"nodes": np.array([0.0, 3.0, 3.0, 6.0, 3.0, 3.0, 6.0, 0.0])}

    def nodes(t, z):
        u, f1, f2 = transistor_nodes(t, z, held["nodes"])
        held["nodes"] = u
        return u, f1, f2

    def rhs(t, z):
        u, f1, f2 = nodes(t, z)
        ue, r, c = 0.1 * np.sin(200 * np.pi * t), p["r"], p["c"]
        return np.array([-(u[0] - ue) / (p["r0"] * c[0]), -(u[2] / r - f1) / c[1],
                         -((u[3] - p["ub"]) / r + p["alpha"] * f1) / c[2], -(u[5] / r - f2) / c[3],
                         -((u[6] - p["ub"]) / r + p["alpha"] * f2) / c[4]])

    return HandModel(rhs, np.array([-3.0, 3.0, 3.0, 3.0, 6.0]), lambda t, z: nodes(t, z)[0], stiff=True)
