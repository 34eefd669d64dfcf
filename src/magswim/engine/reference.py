"""The reference engine: scipy's ``solve_ivp`` with RK45 (Dormand-Prince), as in the paper.

The model's switches (contact on/off, the Heaviside of the absorbed power) are
modes held fixed inside a segment; ``solve_ivp`` locates each switch as a
terminal event and the integration restarts from there in the new mode, so no
step ever straddles a discontinuity.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..physics import model as m
from .base import Advance, Engine, state_scales

_MAX_SEGMENTS = 100000


class ReferenceEngine(Engine):
    name = "reference"

    def advance(self, p, y, contact, h, t0, t1, sample_times=None, stop_on_penetration=False) -> Advance:
        atol = self.rtol * state_scales(p)
        out = np.empty(m.N_STATE)

        def f(t, yy):
            m.rhs(t, yy, p, contact_, h_, out)
            return out.copy()

        y = np.array(y, dtype=float)
        t = float(t0)
        contact_, h_ = int(contact), int(h)
        events = []
        sample_times = np.asarray(sample_times, float) if sample_times is not None else None
        samples = np.full((0 if sample_times is None else len(sample_times), 2), np.nan)
        zmin = zmax = y[0]
        zdmin = zdmax = y[1]
        nfev = nsteps = 0
        stopped = False
        status, message = "ok", ""
        first_step = None
        for _ in range(_MAX_SEGMENTS):
            if t >= t1:
                break
            watched = m.active_events(contact_, h_, stop_on_penetration)
            funcs = []
            for kind, direction, terminal in watched:
                def g(tt, yy, kind=kind):
                    return m.event_value(kind, tt, yy, p)
                g.direction = direction
                g.terminal = terminal
                funcs.append(g)
            sol = solve_ivp(f, (t, t1), y, method="RK45", rtol=self.rtol, atol=atol, events=funcs,
                            dense_output=True, first_step=first_step)
            nfev += sol.nfev
            nsteps += len(sol.t) - 1
            if sol.status == -1:
                status, message = "failed", sol.message
                break
            t_end = sol.t[-1]
            # samples and extrema inside this segment
            if sample_times is not None:
                sel = (sample_times >= t) & (sample_times <= t_end)
                if np.any(sel):
                    samples[sel] = sol.sol(sample_times[sel])[:2].T
            zs = sol.y[0]
            zmin, zmax = min(zmin, zs.min()), max(zmax, zs.max())
            zdmin, zdmax = min(zdmin, sol.y[1].min()), max(zdmax, sol.y[1].max())
            # record events in time order
            fired = []
            for (kind, direction, terminal), te, ye in zip(watched, sol.t_events, sol.y_events):
                for ti, yi in zip(te, ye):
                    fired.append((float(ti), kind, float(yi[0]), float(yi[1]), terminal))
            fired.sort()
            for ti, kind, zi, zdi, terminal in fired:
                if not terminal:
                    events.append((ti, kind, zi, zdi))
                    zmin, zmax = min(zmin, zi), max(zmax, zi)
            y = sol.y[:, -1].copy()
            t = float(t_end)
            if sol.status == 1:  # a terminal event
                term = [e for e in fired if e[4]]
                ti, kind, zi, zdi, _ = term[-1]
                events.append((ti, kind, zi, zdi))
                zmin, zmax = min(zmin, zi), max(zmax, zi)
                if kind == m.EV_PENETRATION:
                    stopped = True
                    break
                if kind == m.EV_EXIT_BOTTOM:
                    stopped = True
                    status = "penetrated"
                    message = "the flap magnet went through the wall (below z0 - delta_c): raise contact.damping"
                    break
                contact_, h_ = m.next_mode(kind, contact_, h_)
                # restart with a step of the size the solver was using
                first_step = None
                if len(sol.t) > 2:
                    first_step = max(min((sol.t[-2] - sol.t[-3]), (t1 - t)), 1e-14 * max(abs(t), 1.0))
                if t1 - t <= 1e-15 * max(abs(t1), 1.0):
                    t = t1
        else:
            status, message = "failed", "too many mode switches in one interval"
        return Advance(y=y, contact=contact_, h=h_, t=t, events=events, samples=samples if sample_times is not None else None,
                       zmin=zmin, zmax=zmax, zdmin=zdmin, zdmax=zdmax, stopped=stopped, nfev=nfev, nsteps=nsteps,
                       status=status, message=message)
