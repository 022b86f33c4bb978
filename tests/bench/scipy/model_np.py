# SPDX-License-Identifier: GPL-3.0-or-later
"""model_np.py - the observer's equations of motion in plain NumPy, as a lab
would script them from the paper (Khairudin, Mohamed, Husain and Mamat,
2013) and docs/model.md, written without flexrig's C model: the mode
shapes from the corrected frequency equation (22) by SciPy's brentq, the
shape integrals by Gauss-Legendre quadrature, and the Lagrangian (26)-(28)
of every mass point of the arm, with each link's axial foreshortening.
make bench's SciPy reference (solve_ivp.py) integrates it, and
tests/python/test_model_np.py checks it against the C model's derivative.

    arm = Arm(load("config/paper.yaml"))
    xdot = arm.deriv(x, volts)        # x = (theta1, theta2, q1, q2, their rates)

Equation numbers are the paper's; docs/paper-errata.md says what replaces
its misprints (eqs. 7, 16, 20-22, 25, 29, 30 and Table 1).
"""
import numpy as np
import yaml
from scipy.linalg import eigh
from scipy.optimize import brentq

NODES = 48  # Gauss-Legendre points along each link: exact to rounding for these shapes

# docs/config.md's defaults for every key the model reads and a file may omit
MODEL_DEFAULTS = {"modes_per_link": 2, "stiffness": "consistent", "damping": "modal",
                  "damping_ratio": 0.02, "pose_theta2_rad": 0.0,
                  "coulomb_smoothing_rad_per_s": 0.01, "foreshortening": True}
DRIVE_DEFAULTS = {"gain_Nm_per_V": 1.0, "viscous_Nms_per_rad": 0.0, "coulomb_Nm": 0.0,
                  "back_emf_Vs_per_rad": 0.0}


def load(path):
    """An experiment file, with the model's defaults filled in."""
    with open(path) as f:
        cfg = yaml.safe_load(f)
    model = dict(MODEL_DEFAULTS, **(cfg.get("model") or {}))
    if isinstance(model["foreshortening"], str):
        model["foreshortening"] = model["foreshortening"] == "true"
    cfg["model"] = model
    rig = cfg["rig"]
    rig["drive"] = [dict(DRIVE_DEFAULTS, **d) for d in rig.get("drive") or [{}, {}]]
    rig["payload"] = dict({"mass_kg": 0.0, "inertia_kgm2": 0.0}, **(rig.get("payload") or {}))
    return cfg


# ---- mode shapes: eqs. (20)-(25)

def frequency_equation(s, mu, j):
    """Eq. (22) with s = beta l, mu = M_L / (rho l), j = J_L / (rho l^3): the
    exponents read as J_L beta^3 / rho and M_L J_L beta^4 / rho^2 (errata)."""
    c, sn, ch, sh = np.cos(s), np.sin(s), np.cosh(s), np.sinh(s)
    return (1 + c * ch - mu * s * (sn * ch - c * sh) - j * s**3 * (sn * ch + c * sh)
            + mu * j * s**4 * (1 - c * ch))


class Link:
    """One link's assumed modes: clamped at its hub, a tip mass M_L and tip
    inertia J_L at its free end, normalised so that (1/l) int phi^2 = 1 and
    phi(l) > 0 (eq. 20; the paper's factor m_i is only a scale)."""

    def __init__(self, n, length_m, mass_kg, ei_Nm2, tip_mass_kg, tip_inertia_kgm2):
        self.l, self.rho, self.ei = length_m, mass_kg / length_m, ei_Nm2  # rho per length
        mu = tip_mass_kg / (self.rho * length_m)
        j = tip_inertia_kgm2 / (self.rho * length_m**3)
        # the first n roots of (22), divided by cosh s so that it stays finite
        f = lambda s: frequency_equation(s, mu, j) / np.cosh(s)
        grid = np.arange(1e-6, 20.0 * n + 40.0, 0.005)
        vals = f(grid)
        sign_change = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0][:n]
        if len(sign_change) < n:
            raise ValueError("model_np.py: fewer than %d roots of eq. (22)" % n)
        s = np.array([brentq(f, grid[i], grid[i + 1], xtol=1e-15) for i in sign_change])
        self.beta = s / length_m
        # eq. (21) at beta l: the shear condition at the tip
        self.gamma = ((np.sin(s) - np.sinh(s) + mu * s * (np.cos(s) - np.cosh(s)))
                      / (np.cos(s) + np.cosh(s) - mu * s * (np.sin(s) - np.sinh(s))))
        self.clamped_hz = self.beta**2 * np.sqrt(ei_Nm2 / self.rho) / (2 * np.pi)  # eq. (23)
        self.scale = np.ones_like(s)  # C of eq. (20): first 1, then normalised
        x, w = gauss(length_m)
        sq = w @ self.shape(x) ** 2
        self.scale = np.sqrt(length_m / sq) * np.sign(self.shape(np.array([length_m]))[0])

    def shape(self, x, order=0):
        """phi_k(x) (eq. 20, its bracket put back) and its x-derivatives: (len(x), n)."""
        u = np.outer(x, self.beta)
        c, s, ch, sh = np.cos(u), np.sin(u), np.cosh(u), np.sinh(u)
        a, b = {0: (c - ch, s - sh), 1: (-s - sh, c - ch), 2: (-c - ch, -s - sh)}[order]
        return self.scale * self.beta**order * (a + self.gamma * b)


def gauss(length_m):
    """Gauss-Legendre nodes and weights on [0, length_m]."""
    t, w = np.polynomial.legendre.leggauss(NODES)
    return 0.5 * length_m * (t + 1), 0.5 * length_m * w


def slope_integral(link, x):
    """H(x) = int_0^x phi' phi'^T: the axial shortening u(x) = -1/2 q^T H(x) q
    of a bent inextensible link (docs/model.md, Axial foreshortening)."""
    h = np.empty((len(x), len(link.beta), len(link.beta)))
    for p, xp in enumerate(x):
        xi, w = gauss(xp)
        d = link.shape(xi, 1)
        h[p] = (w * d.T) @ d
    return h


# ---- the arm

class Arm:
    """M(x) xddot + c(x, xdot) + K q + D xdot = tau (eq. 28) for x = (theta1,
    theta2, q1, q2), theta2 relative to link 1's tip."""

    def __init__(self, cfg):
        rig, model = cfg["rig"], cfg["model"]
        l1c, l2c = rig["links"]
        n = self.n = int(model["modes_per_link"])
        N = self.N = 2 + 2 * n
        mp = float(rig["payload"]["mass_kg"])
        jp = float(rig["payload"]["inertia_kgm2"])
        m2, len2 = float(l2c["mass_kg"]), float(l2c["length_m"])
        mh2 = float(rig["hub2_mass_kg"])
        jh1, jh2 = float(l1c["hub_inertia_kgm2"]), float(l2c["hub_inertia_kgm2"])
        # tip loads that shape the modes, eqs. (24)-(25), J_o2 = m2 l2^2 / 3
        ml1 = m2 + mh2 + mp
        jl1 = m2 * len2**2 / 3 + jh2 + jp + mp * len2**2
        self.link1 = Link(n, float(l1c["length_m"]), float(l1c["mass_kg"]),
                          float(l1c["flexural_rigidity_Nm2"]), ml1, jl1)
        self.link2 = Link(n, len2, m2, float(l2c["flexural_rigidity_Nm2"]), mp, jp)

        # Each link as point masses: its quadrature nodes (rho dx) and a point
        # at its tip, hub 2's mass on link 1 and the payload on link 2 (eqs. 6, 16).
        self.pts = []
        for link, tip_kg in ((self.link1, mh2), (self.link2, mp)):
            x, w = gauss(link.l)
            x = np.append(x, link.l)
            pts = {"x": x, "m": np.append(link.rho * w, tip_kg), "phi": link.shape(x)}
            if model["foreshortening"]:
                pts["H"] = slope_integral(link, x)
            else:  # the first-order kinematics of eqs. (1)-(5)
                pts["H"] = np.zeros((len(x), n, n))
            self.pts.append(pts)
        self.mass_kg = np.concatenate([p["m"] for p in self.pts])
        self.slope1 = self.link1.shape(np.array([self.link1.l]), 1)[0]  # w1'(l1) = slope1 . q1
        self.slope2 = self.link2.shape(np.array([len2]), 1)[0]

        # rotors (eq. 7, no gear ratio: J_h is the joint's) and the payload's
        # rotation (eq. 16): J Omega^2 / 2 with Omega = g . xdot, g constant
        g_hub1, g_hub2, g_pay = np.zeros(N), np.zeros(N), np.zeros(N)
        g_hub1[0] = 1
        g_hub2[:2 + n] = np.concatenate([[1, 1], self.slope1])  # link 2's absolute rate
        g_pay[:] = g_hub2
        g_pay[2 + n:] = self.slope2
        self.m_rot = (jh1 * np.outer(g_hub1, g_hub1) + jh2 * np.outer(g_hub2, g_hub2)
                      + jp * np.outer(g_pay, g_pay))

        # stiffness from the strain energy (17), or the paper's (29)
        self.K = np.zeros((N, N))
        for k, link in ((2, self.link1), (2 + n, self.link2)):
            if model["stiffness"] == "paper":
                w = 2 * np.pi * link.clamped_hz
                self.K[k:k + n, k:k + n] = np.diag(w**2 * link.rho * link.l)
            else:
                x, wq = gauss(link.l)
                dd = link.shape(x, 2)
                self.K[k:k + n, k:k + n] = link.ei * (wq * dd.T) @ dd
        # damping: each coupled mode at rest gets the ratio (modal), or eq. (30)
        self.D = np.zeros((N, N))
        if model["damping"] == "paper":
            self.D[2:, 2:] = np.diag(0.1 * np.sqrt(np.diag(self.K)[2:]))
        else:
            m0 = self.mass_matrix(self.rest(float(model["pose_theta2_rad"])))
            lam, v = eigh(self.K, m0)  # v^T M0 v = I; the two rigid modes first
            mv = m0 @ v[:, 2:]
            self.D = (mv * 2 * float(model["damping_ratio"]) * np.sqrt(lam[2:])) @ mv.T

        # drives (docs/model.md, Drive): tau = k V - (b + k k_e) w - tau_c tanh(w / w_s)
        d = rig["drive"]
        self.gain = np.array([float(v["gain_Nm_per_V"]) for v in d])
        self.viscous = np.array([float(v["viscous_Nms_per_rad"]) + float(v["gain_Nm_per_V"])
                                 * float(v["back_emf_Vs_per_rad"]) for v in d])
        self.coulomb = np.array([float(v["coulomb_Nm"]) for v in d])
        self.smooth = float(model["coulomb_smoothing_rad_per_s"])

    def rest(self, theta2_rad=0.0):
        pos = np.zeros(self.N)
        pos[1] = theta2_rad
        return pos

    def points(self, pos, vel):
        """Every mass point's position, velocity Jacobian and velocity-product
        acceleration (r_ddot = J xddot + a), as complex numbers in link 1's
        frame: the kinetic energy is the same in any frame, and so are
        M = sum m J^H J and c = sum m J^H a, the terms of Lagrange's equations
        (26)-(27) for point masses.  Link 2's frame turns by link 1's tip
        slope (the rotation of eq. 2), and a point at x on link i sits at
        (x + u_i(x), w_i(x)) in its frame, w_i = phi q_i (eq. 19)."""
        n, p1, p2 = self.n, self.pts[0], self.pts[1]
        q1, q2, q1d, q2d = pos[2:2 + n], pos[2 + n:], vel[2:2 + n], vel[2 + n:]
        w1 = vel[0]                                   # link 1's frame rate

        # link 1, its nodes and hub 2 (the last point)
        h1 = p1["H"] @ q1                             # H1(x) q1
        r1 = p1["x"] - 0.5 * (h1 @ q1) + 1j * (p1["phi"] @ q1)
        r1d = -(h1 @ q1d) + 1j * (p1["phi"] @ q1d)    # rate in link 1's frame
        j1 = np.zeros((len(r1), self.N), complex)
        j1[:, 0] = 1j * r1
        j1[:, 2:2 + n] = -h1 + 1j * p1["phi"]
        # r = e^(i theta1) r1: Coriolis, centripetal, and u1's own qd' H qd
        a1 = 2j * w1 * r1d - w1**2 * r1 - (p1["H"] @ q1d) @ q1d

        # link 2 and the payload (the last point), about hub 2 at r1[-1]
        psi = pos[1] + self.slope1 @ q1
        w2 = w1 + vel[1] + self.slope1 @ q1d          # link 2's absolute rate
        turn = np.exp(1j * psi)
        h2 = p2["H"] @ q2
        z2 = p2["x"] - 0.5 * (h2 @ q2) + 1j * (p2["phi"] @ q2)
        z2d = -(h2 @ q2d) + 1j * (p2["phi"] @ q2d)
        rel = 1j * turn * z2                          # d(point)/d(psi)
        j2 = np.tile(j1[-1], (len(z2), 1))            # hub 2's motion
        j2[:, 0] += rel
        j2[:, 1] = rel
        j2[:, 2:2 + n] += np.outer(rel, self.slope1)
        j2[:, 2 + n:] = turn * (-h2 + 1j * p2["phi"])
        # hub 2's, then the same three terms in link 2's frame at its rate
        a2 = a1[-1] + turn * (-w2**2 * z2 + 2j * w2 * z2d - (p2["H"] @ q2d) @ q2d)
        return np.concatenate([j1, j2]), np.concatenate([a1, a2])

    def mass_matrix(self, pos):
        """M(x) of eq. (28): sum m J^H J over the points, and the rotors."""
        j, _ = self.points(pos, np.zeros(self.N))
        return ((j.conj().T * self.mass_kg) @ j).real + self.m_rot

    def drive(self, vel, volts):
        """The generalized forces of the drives, F = (tau1, tau2, 0, ..., 0) (eq. 28)."""
        w = vel[:2]
        tau = self.gain * volts - self.viscous * w
        tau = tau - np.where(self.coulomb > 0, self.coulomb * np.tanh(w / self.smooth), 0.0)
        return np.concatenate([tau, np.zeros(self.N - 2)])

    def deriv(self, x, volts):
        """d/dt (pos, vel): M acc = F - c - K pos - D vel (eq. 28)."""
        pos, vel = x[:self.N], x[self.N:]
        j, a = self.points(pos, vel)
        jm = j.conj().T * self.mass_kg
        m = (jm @ j).real + self.m_rot
        c = (jm @ a).real
        rhs = self.drive(vel, np.asarray(volts, float)) - c - self.K @ pos - self.D @ vel
        return np.concatenate([vel, np.linalg.solve(m, rhs)])

    def coupled_hz(self, theta2_rad=0.0):
        """Eigenfrequencies of K v = w^2 M0 v at rest, the two rigid modes left out."""
        lam = eigh(self.K, self.mass_matrix(self.rest(theta2_rad)), eigvals_only=True)
        return np.sqrt(np.maximum(lam[2:], 0)) / (2 * np.pi)


def profile(cfg):
    """volts(t): each joint's bang-bang (or zero) profile, held over each
    loop period from the tick that starts it, as the loop holds the DAC."""
    joints = cfg["profile"]["joints"]
    if (cfg["profile"].get("shaper") or {}).get("type", "none") != "none":
        raise ValueError("model_np.py: profile.shaper is not transcribed")
    for jt in joints:
        if jt["type"] not in ("bang-bang", "zero"):
            raise ValueError("model_np.py: profile type %s is not transcribed" % jt["type"])
    period = float(cfg.get("loop", {}).get("period_ms", 10)) * 1e-3

    def volts(t):
        tick = period * np.floor(t / period + 1e-9)
        v = np.zeros(2)
        for k, jt in enumerate(joints):
            if jt["type"] == "bang-bang":
                a, t0 = float(jt["amplitude_V"]), float(jt.get("start_s", 0))
                if t0 <= tick < float(jt["switch_s"]):
                    v[k] = a
                elif float(jt["switch_s"]) <= tick < float(jt["stop_s"]):
                    v[k] = -a
        return v

    return volts
