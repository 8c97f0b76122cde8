"""A small pure-NumPy implementation of docs/model.md, Sects. 1-5, kept as a test oracle.

It is written from the model, not from the Fortran: every granule pair (i < j)
is a candidate contact, vectorised over pairs and walls; the same state layout
and energy ledger; classical RK4.  Constants that are derived (Hertz k, c from
restitution, k_t, c_t, dt) are taken from the kernel's ``prepare`` and checked
against closed forms by their own tests.  Slow by design: it is the reference.
"""

from __future__ import annotations

import numpy as np

N_LEDGER = 6


class Oracle:
    def __init__(self, cfg, info):
        self.M, self.K, self.C = cfg.primary.mass, cfg.primary.stiffness, cfg.primary.damping
        self.l = cfg.container.width
        self.h = cfg.container.lid_height
        self.n = info["number"]
        self.r = cfg.granules.radius
        self.m = info["particle_mass"]
        self.I = info["particle_inertia"]
        self.g = cfg.run.gravity
        self.dt = info["dt"]
        self.a_b = cfg.excitation.base_acceleration
        self.w = info["omega"]
        self.t_ramp = info["ramp_time"]
        self.law = cfg.contact.damping_law
        self.friction = cfg.contact.friction_law
        self.no_tension = cfg.contact.no_tension
        self.v_slip = cfg.contact.slip_velocity
        # contact constants: (k, c, mu, kt, ct) for walls and pairs
        self.wall = (info["k_wall"], info["c_wall"], cfg.contact.mu_wall, info["kt_wall"],
                     _ct(info["kt_wall"], self.m, cfg.contact.restitution_wall))
        self.gran = (info["k_granule"], info["c_granule"], cfg.contact.mu_granule,
                     info["kt_granule"], _ct(info["kt_granule"], self.m / 2, cfg.contact.restitution_granule))
        self.I_idx, self.J_idx = np.triu_indices(self.n, 1)

    # ---- layout: [x_m, v_m, z_h, z_v, th, v_h, v_v, w, ledger(6), xi_wall(n, 4), xi_pair(npairs)]
    def size(self):
        return 2 + 6 * self.n + N_LEDGER + 4 * self.n + len(self.I_idx)

    def split(self, y):
        n = self.n
        zh, zv, th, vh, vv, w = (y[2 + k * n:2 + (k + 1) * n] for k in range(6))
        o = 2 + 6 * n + N_LEDGER
        return zh, zv, th, vh, vv, w, y[o:o + 4 * n].reshape(n, 4), y[o + 4 * n:]

    def base(self, t):
        x0 = self.a_b / self.w**2
        s, c = np.sin(self.w * t), np.cos(self.w * t)
        if self.t_ramp > 0 and t < self.t_ramp:
            tau = t / self.t_ramp
            R = tau**3 * (10 - 15 * tau + 6 * tau**2)
            R1 = 30 * tau**2 * (1 - tau)**2 / self.t_ramp
            R2 = 60 * tau * (1 - tau) * (1 - 2 * tau) / self.t_ramp**2
        else:
            R, R1, R2 = 1.0, 0.0, 0.0
        return (-x0 * R * s, -x0 * (R1 * s + R * self.w * c),
                -x0 * (R2 * s + 2 * R1 * self.w * c - R * self.w**2 * s))

    def normal(self, cp, d, dd):
        k, c = cp[0], cp[1]
        fel = k * d**1.5
        fn = fel + (c * d**0.25 * dd if self.law == "hertz" else c * dd)
        if self.no_tension:
            fn = np.maximum(fn, 0.0)
        return fn, fel

    def tangential(self, cp, fn, s, xi):
        mu, kt, ct = cp[2], cp[3], cp[4]
        if self.friction == "history":
            ft = -kt * xi - ct * s
            cap = mu * fn
            ft = np.where(np.abs(ft) > cap, np.sign(ft) * cap, ft)
            return ft, -ft * s, s      # (the spring's energy: booked by `step` from xi)
        if self.friction == "sgn":
            ft = -mu * fn * np.sign(s)
        else:
            ft = -mu * fn * np.tanh(s / self.v_slip)
        return ft, -ft * s, np.zeros_like(s)

    def project(self, cp, fn, active, xi):
        mu, kt = cp[2], cp[3]
        new = np.where(~active | (fn <= 0), 0.0,
                       np.where(kt * np.abs(xi) > mu * fn, np.sign(xi) * mu * fn / max(kt, 1e-300), xi))
        new = np.where(xi == 0, xi, new)
        return new, 0.5 * kt * (xi**2 - new**2)

    def rhs(self, t, y, project=False):
        n, r = self.n, self.r
        zh, zv, th, vh, vv, w, xw, xp = self.split(y)
        xm, vm = y[0], y[1]
        xb, vb, _ = self.base(t)
        fx = np.zeros(n)
        fy = np.full(n, -self.m * self.g)
        tq = np.zeros(n)
        dxw = np.zeros((n, 4))
        dxp = np.zeros(len(xp))
        P = np.zeros(4)  # normal_wall, normal_granule, friction_wall, friction_granule
        fc = 0.0
        # pairs
        I, J = self.I_idx, self.J_idx
        if len(I):
            dx, dz = zh[I] - zh[J], zv[I] - zv[J]
            d = np.hypot(dx, dz)
            act = d < 2 * r
            if project:
                fn0 = np.zeros(len(I))
                nx0, ny0 = dx / np.where(act, d, 1), dz / np.where(act, d, 1)
                dd0 = -((vh[I] - vh[J]) * nx0 + (vv[I] - vv[J]) * ny0)
                fn0[act] = self.normal(self.gran, (2 * r - d)[act], dd0[act])[0]
                xp, shed = self.project(self.gran, fn0, act, xp)
                y[2 + 10 * n + N_LEDGER:] = xp
                y[2 + 6 * n + 5] += shed.sum()
            I, J, dx, dz, d = I[act], J[act], dx[act], dz[act], d[act]
            nx, ny = dx / d, dz / d
            delta = 2 * r - d
            dvx, dvy = vh[I] - vh[J], vv[I] - vv[J]
            dd = -(dvx * nx + dvy * ny)
            fn, fel = self.normal(self.gran, delta, dd)
            arm = d / 2  # centre to the contact point, mid-overlap
            s = -dvx * ny + dvy * nx - arm * (w[I] + w[J])
            ft, pw, dxi = self.tangential(self.gran, fn, s, xp[act])
            dxp[act] = dxi
            fxk, fyk = fn * nx - ft * ny, fn * ny + ft * nx
            np.add.at(fx, I, fxk); np.add.at(fy, I, fyk)
            np.add.at(fx, J, -fxk); np.add.at(fy, J, -fyk)
            np.add.at(tq, I, -arm * ft); np.add.at(tq, J, -arm * ft)
            P[1] += np.sum((fn - fel) * dd)
            P[3] += np.sum(pw)
        # walls: (overlap, approach rate, slip, normal direction on granule, torque sign, slot)
        # (overlap, approach rate, slip without rotation, rotation sign in slip, normal, slot)
        walls = [
            (r - zv, -vv, vh - vm, +1.0, (0.0, 1.0), 0),
            (r - (zh - xm), -(vh - vm), vv, -1.0, (1.0, 0.0), 2),
            (r - (xm + self.l - zh), vh - vm, vv, +1.0, (-1.0, 0.0), 3),
        ]
        if self.h > 0:
            walls.append((r - (self.h - zv), vv, vh - vm, -1.0, (0.0, -1.0), 1))
        for delta, dd, s0, tsign, (ex, ey), slot in walls:
            arm = r - delta  # centre to the wall surface
            s = s0 + tsign * arm * w
            act = delta > 0
            fn = np.zeros(n)
            fel = np.zeros(n)
            fn[act], fel[act] = self.normal(self.wall, delta[act], dd[act])
            if project:
                xw[:, slot], shed = self.project(self.wall, fn, act, xw[:, slot])
                y[2 + 6 * n + 4] += shed.sum()
            ft, pw, dxi = self.tangential(self.wall, fn, s, xw[:, slot])
            ft, pw, dxi = (np.where(act, q, 0.0) for q in (ft, pw, dxi))
            dxw[:, slot] = dxi
            # the tangent is +x on floor and lid, +y on the side walls
            tx, ty = (1.0, 0.0) if ey != 0 else (0.0, 1.0)
            fx += fn * ex + ft * tx
            fy += fn * ey + ft * ty
            tq += tsign * arm * ft
            fc += -np.sum(fn * ex) - np.sum(ft * tx)
            P[0] += np.sum(np.where(act, (fn - fel) * dd, 0.0))
            P[2] += np.sum(pw)
        if project:
            y[2 + 6 * n + N_LEDGER:2 + 10 * n + N_LEDGER] = xw.ravel()
        x, xd = xm - xb, vm - vb
        am = (-self.K * x - self.C * xd + fc) / self.M
        ledger = [-(self.K * x + self.C * xd) * vb, self.C * xd * xd, *P]
        return np.concatenate([[vm, am], vh, vv, w, fx / self.m, fy / self.m, tq / self.I,
                               ledger, dxw.ravel(), dxp])

    def springs(self, y):
        """Energy of the slip springs in y: the walls', the pairs' [J]."""
        *_, xw, xp = self.split(y)
        return 0.5 * self.wall[3] * np.sum(xw**2), 0.5 * self.gran[3] * np.sum(xp**2)

    def step(self, t, y):
        """One RK4 step; the friction entries book the springs' energy as capped at the
        step's start less their energy at its end (docs/model.md, Sect. 6)."""
        h = self.dt
        k1 = self.rhs(t, y, project=True)
        start = self.springs(y)
        k2 = self.rhs(t + h / 2, y + h / 2 * k1)
        k3 = self.rhs(t + h / 2, y + h / 2 * k2)
        k4 = self.rhs(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        end = self.springs(y)
        y[2 + 6 * self.n + 4] += start[0] - end[0]
        y[2 + 6 * self.n + 5] += start[1] - end[1]
        return y

    def from_state(self, state):
        """Oracle state vector from a granudamp State (pair history mapped onto all pairs)."""
        n = self.n
        xp = np.zeros(len(self.I_idx))
        if state.pairs is not None and len(state.pairs):
            index = {(i, j): k for k, (i, j) in enumerate(zip(self.I_idx, self.J_idx))}
            for (i, j), v in zip(state.pairs, state.xi_pair):
                xp[index[(int(i), int(j))]] = v
        xw = np.zeros((n, 4)) if state.xi_wall is None else np.asarray(state.xi_wall)
        return np.concatenate([[state.x_m, state.v_m], state.z_h, state.z_v, state.theta,
                               state.v_h, state.v_v, state.omega, state.ledger, xw.ravel(), xp])

    def run(self, y, nsteps, step0=0):
        y = np.array(y, dtype=float)
        for k in range(nsteps):
            y = self.step((step0 + k) * self.dt, y)
        return y


def _ct(kt, m_eff, e):
    zeta = -np.log(e) / np.sqrt(np.pi**2 + np.log(e)**2)
    return 2 * zeta * np.sqrt(kt * m_eff / 3)
