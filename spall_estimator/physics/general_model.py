# Copyright 2026 spall_estimator maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
General dynamic bearing model in the radial plane (Sect. 3 of the paper).

Rigid bodies: the inner ring (2 DOF, carrying the radial load), the outer
ring (2 DOF, on the pedestal's spring and damper) and every ball (a radial
DOF, its azimuth set by the cage at cage speed). Hertz contacts with the
diametral clearance, contact damping from Eq. 49-53, and a spall in the
outer race at the bottom of the load zone: two edges rounded with the edge
radius and a floor at the spall depth. Ball-edge and ball-floor contacts use
the hybrid contact model of Fig. 10: spring-dashpot for continuous contact,
elastic impact (Eq. 34) or impact with permanent indentation (Eq. 54-58),
chosen at each impact's start by the ``1e-5 c_0`` speed threshold and held
until the deflection's second derivative turns positive.

Coordinates: x horizontal, y vertical (up), origin at the outer ring's static
centre. Ball azimuth ``θ`` is measured from the bottom (the spall centre) in
the rolling direction; a ball's outward unit vector is ``(sin θ, -cos θ)``.

Time stepping is velocity Verlet, one force evaluation a step, on a grid of
*cells* of ``cell_dt`` seconds: one step a cell while no ball is near the
spall and no impact is under way. A cell with a ball near the spall is
multi-rate (impulse r-RESPA): that ball, its two neighbours (they share the
load it sheds) and the rings take ``n_sub`` steps, while the other balls'
forces, evaluated at the cell's ends, kick the rings by half a cell at each
end; a ball in free flight over the spall that cannot touch anything within
the next cells does not call for fine steps. ``multirate=False`` steps every
ball finely instead (the reference the multi-rate scheme is tested against:
A-D within 0.1%, impact peaks within 1%). The kernel returns the outer ring's
vertical acceleration averaged over each cell (the exact velocity change
divided by the cell length), the first stage of the anti-aliasing chain.

It is compiled with numba (cached on disk). The kernel and its helpers are
compiled without numba's reference counting (``_nrt=False``: they allocate
nothing; the caller hands in scratch arrays): the counting of a dozen array
arguments per call took more time than the force evaluation itself. The
force routine, the hybrid contact and the event log are inlined into the
kernel (``inline='always'``): each call passed a dozen arrays as structures
and cost more than its work (the kernel 1.3-1.5 x faster, the same events to
1e-7; the first compilation 48 s instead of 20 s). They are compiled with
the fast-math flags that keep IEEE NaN and infinity semantics (contract,
reciprocal, reassociation, approximate functions, no signed zeros).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numba
import numpy as np
import numpy.typing as npt
from scipy.optimize import root

from spall_estimator.physics.bearing import Bearing

#: numba options of the kernel and its helpers (see the module docstring)
KERNEL = {'cache': True, '_nrt': False, 'error_model': 'numpy',
          'fastmath': {'contract', 'arcp', 'afn', 'reassoc', 'nsz'}}

# --- indices into the parameter vector handed to the kernel ----------------------------
P_N_BALLS, P_RB, P_RIR, P_ROR, P_MB, P_MI, P_MO, P_KO, P_CO, P_G, P_KI, P_KOC, P_N = range(13)
P_C, P_LOAD, P_W0, P_ALPHA, P_RE, P_DEPTH, P_VPL, P_E, P_PRE, P_POST = range(13, 23)
P_SPALL, P_WEIGHT, P_SIN_A, P_COS_A = 23, 24, 25, 26
N_PARAMS = 27

# --- event kinds logged by the kernel ------------------------------------------------
EV_ENTRY = 0        # ball centre passes the leading edge's azimuth
EV_DISCONNECT = 1   # B: ball loses both raceways (inner race and leading edge)
EV_IMPACT = 2       # C: trailing-edge contact starts (value: impact speed, m/s)
EV_PEAK = 3         # largest trailing-edge force of that impact (value: force, N)
EV_FLOOR = 4        # floor contact starts (value: impact speed, m/s)
EV_MODEL = 5        # impact model chosen at an impact start (value: 1 elastic, 2 plastic)
EVENT_NAMES = ('entry', 'disconnect', 'impact', 'peak', 'floor', 'model')

#: a ball flying over the spall is stepped coarsely only while every gap stays wider [m]
FLIGHT_MARGIN = 5e-8
#: the fine step starts this long before a ball reaches the leading edge's azimuth and
#: ends this long after it passes the trailing edge's [s] (plus 1% of the spall's half
#: angle each). Measured against every ball on the fine step (6 cases, 2 s each, issue
#: 17): 0.05 / 0.1 ms keep the output within 4e-4 of it (rms of the difference over
#: the rms), as 0.3 / 0.5 ms did, at half the fine cells (9.6% -> 4.9% at 2 mm, 20
#: rps); A-to-D and impact peaks the same to 2e-5; 0 / 0 gave 2.5e-3
FINE_BEFORE = 0.05e-3
FINE_AFTER = 0.1e-3

# contact slots of the hybrid model, per ball
C_LEAD, C_TRAIL, C_FLOOR = 0, 1, 2


@numba.njit(inline='always', **KERNEL)
def _hertz(k, d, n):
    if n == 1.5:
        return k * d * math.sqrt(d)
    return k * d ** n


@numba.njit(**KERNEL)
def _ball_motion(r, rd, s, c, w):
    """
    Position [m] and velocity [m/s] of a ball centre: ``(x, y, vx, vy)``.

    From its radius ``r`` [m], radial speed ``rd`` [m/s], the sine ``s`` and cosine ``c``
    of its azimuth and the cage speed ``w`` [rad/s]: radial plus cage-driven tangential.
    """
    return r * s, -r * c, rd * s + r * w * c, -rd * c + r * w * s


@numba.njit(inline='always', **KERNEL)
def _turn(b, th, sn, cs, angle, c, s):
    """
    Turn ball ``b`` by ``angle`` [rad]: its azimuth, its sine and cosine.

    These are rotated by the precomputed ``c = cos(angle)`` and ``s = sin(angle)`` (no
    trigonometry in the step).
    """
    th[b] += angle
    s_new = sn[b] * c + cs[b] * s
    cs[b] = cs[b] * c - sn[b] * s
    sn[b] = s_new


@numba.njit(inline='always', **KERNEL)
def _hybrid_force(d, dd, b, c, st, par, dt):
    """
    Hybrid contact force of one spall contact; updates its state row.

    st[b, c, :] = model, v_imp, d_max, d_p, prev_rate, in_contact, unloading, k_u, peak
    """
    k = par[P_KOC]
    n = par[P_N]
    cdamp = par[P_C]
    e = par[P_E]
    if d <= 0.0:
        st[b, c, 5] = 0.0
        st[b, c, 0] = 0.0
        st[b, c, 3] = 0.0
        st[b, c, 6] = 0.0
        return 0.0, 0
    started = 0
    if st[b, c, 5] == 0.0:
        st[b, c, 5] = 1.0
        st[b, c, 6] = 0.0
        st[b, c, 8] = 0.0
        st[b, c, 7] = k
        st[b, c, 3] = 0.0
        if dd > 0.0:
            started = 1
            st[b, c, 1] = dd
            st[b, c, 2] = d
            st[b, c, 0] = 2.0 if dd > par[P_VPL] else 1.0
        else:
            st[b, c, 0] = 0.0
        st[b, c, 4] = dd
    else:
        # impact models hold until the deflection's second derivative turns positive
        if st[b, c, 0] != 0.0 and (dd - st[b, c, 4]) / dt > 0.0:
            if st[b, c, 0] == 2.0:
                # continue as a spring-dashpot on the indented surface: no force jump
                dm = st[b, c, 2]
                dp = st[b, c, 3]
                st[b, c, 7] = _hertz(k, dm, n) / (dm - dp) ** n
            st[b, c, 0] = 0.0
        st[b, c, 4] = dd
    model = st[b, c, 0]
    if model == 1.0:
        f = _hertz(k, d, n) * (1.0 + 3.0 * (1.0 - e * e) * dd / (4.0 * st[b, c, 1]))
    elif model == 2.0:
        if st[b, c, 6] == 0.0 and dd >= 0.0:
            # loading branch: Hertz up to the largest deflection
            if d > st[b, c, 2]:
                st[b, c, 2] = d
            f = _hertz(k, d, n)
        else:
            if st[b, c, 6] == 0.0:
                # Eq. 54-58: delta_p = (n+1) m_eff v^2 (1-e^2) / (2 F_m); with F_m = k d_m^n
                # and Eq. 55 this is (1 - e^2) d_m, anchored at the largest deflection
                st[b, c, 6] = 1.0
                st[b, c, 3] = (1.0 - e * e) * st[b, c, 2]
            dm = st[b, c, 2]
            dp = st[b, c, 3]
            if d > dp:
                f = _hertz(k, dm, n) * ((d - dp) / (dm - dp)) ** n
            else:
                f = 0.0
    else:
        dp = st[b, c, 3]
        if d > dp:
            f = _hertz(st[b, c, 7], d - dp, n) + cdamp * dd
        else:
            f = 0.0
    if f < 0.0:
        f = 0.0
    return f, started


@numba.njit(inline='always', **KERNEL)
def _forces(q, v, r, rd, sn, cs, w, par, st, acc, rdd, fb, dt, log_state, sel, fring):
    """
    Accelerations of rings and of the selected balls; returns 0.

    q, v: rings' positions and velocities [xi, yi, xo, yo]; r, rd: ball radii and
    radial speeds; sn, cs: sine and cosine of the ball azimuths; w: cage speed; sel:
    the balls to evaluate (booleans). Writes, for the selected balls only, rdd (radial
    accelerations), fb[b, :] = inner force, outer/leading force, trailing force, floor
    force [N], and fring[b, :] = the ball's force on the rings (inner x, y, outer x, y)
    [N]; acc (rings) gets the pedestal, load and gravity terms plus the selected
    balls' forces.
    """
    nb = int(par[P_N_BALLS])
    rb = par[P_RB]
    rir = par[P_RIR]
    ror = par[P_ROR]
    mb = par[P_MB]
    n = par[P_N]
    ki = par[P_KI]
    koc = par[P_KOC]
    cdamp = par[P_C]
    g = par[P_G]
    spall = par[P_SPALL] > 0.0
    re = par[P_RE]
    rfl = ror + par[P_DEPTH]
    sa = par[P_SIN_A]
    ca = par[P_COS_A]
    tan_a = sa / ca
    redge = ror + re
    touch_in2 = (rir + rb) * (rir + rb)
    fix = 0.0
    fiy = 0.0
    fox = 0.0
    foy = 0.0
    xi = q[0]
    yi = q[1]
    xo = q[2]
    yo = q[3]
    for b in range(nb):
        if not sel[b]:
            continue
        fix0 = fix
        fiy0 = fiy
        fox0 = fox
        foy0 = foy
        s = sn[b]
        c = cs[b]
        px, py, vx, vy = _ball_motion(r[b], rd[b], s, c, w)
        frx = 0.0
        fry = 0.0
        # ---- inner raceway
        dx = px - xi
        dy = py - yi
        d2 = dx * dx + dy * dy
        fin = 0.0
        if d2 < touch_in2:
            # in contact: only then the distance and the normal (no square root otherwise)
            dist = math.sqrt(d2)
            inv = 1.0 / dist
            nx = dx * inv
            ny = dy * inv
            defl = rir + rb - dist
            rate = -((vx - v[0]) * nx + (vy - v[1]) * ny)
            fin = _hertz(ki, defl, n) + cdamp * rate
            if fin < 0.0:
                fin = 0.0
            frx += fin * nx
            fry += fin * ny
            fix -= fin * nx
            fiy -= fin * ny
        # ---- outer ring: raceway, or the spall's edges and floor
        dx = px - xo
        dy = py - yo
        dist = math.sqrt(dx * dx + dy * dy)
        inv = 1.0 / dist
        nx = dx * inv
        ny = dy * inv
        fout = 0.0
        ftr = 0.0
        ffl = 0.0
        over = spall and (-dy > 0.0) and (abs(dx) < tan_a * (-dy))
        if not over:
            defl = dist + rb - ror
            if defl > 0.0:
                rate = (vx - v[2]) * nx + (vy - v[3]) * ny
                fout = _hertz(koc, defl, n) + cdamp * rate
                if fout < 0.0:
                    fout = 0.0
                frx -= fout * nx
                fry -= fout * ny
                fox += fout * nx
                foy += fout * ny
            if spall and log_state:
                # leaving the spall region resets the spall contacts
                for cc in range(3):
                    if st[b, cc, 5] != 0.0:
                        st[b, cc, 5] = 0.0
                        st[b, cc, 0] = 0.0
                        st[b, cc, 3] = 0.0
        else:
            for cc in range(2):
                sgn = -1.0 if cc == C_LEAD else 1.0
                ex = xo + sgn * redge * sa
                ey = yo - redge * ca
                ux = px - ex
                uy = py - ey
                de = math.sqrt(ux * ux + uy * uy)
                ux /= de
                uy /= de
                defl = rb + re - de
                # rate of the deflection: approach of the ball towards the edge
                rate = -((vx - v[2]) * ux + (vy - v[3]) * uy)
                if log_state:
                    f, started = _hybrid_force(defl, rate, b, cc, st, par, dt)
                else:
                    f = 0.0
                    if defl > 0.0:
                        f = max(_hertz(koc, defl, n) + cdamp * rate, 0.0)
                    started = 0
                if f > 0.0:
                    frx += f * ux
                    fry += f * uy
                    fox -= f * ux
                    foy -= f * uy
                if cc == C_LEAD:
                    fout = f
                else:
                    ftr = f
                    if started == 1 and log_state:
                        st[b, cc, 8] = -1.0  # marks an impact start for the event log
            defl = dist + rb - rfl
            rate = (vx - v[2]) * nx + (vy - v[3]) * ny
            if log_state:
                ffl, started = _hybrid_force(defl, rate, b, C_FLOOR, st, par, dt)
                if started == 1:
                    st[b, C_FLOOR, 8] = -1.0
            elif defl > 0.0:
                ffl = max(_hertz(koc, defl, n) + cdamp * rate, 0.0)
            if ffl > 0.0:
                frx -= ffl * nx
                fry -= ffl * ny
                fox += ffl * nx
                foy += ffl * ny
        fb[b, 0] = fin
        fb[b, 1] = fout
        fb[b, 2] = ftr
        fb[b, 3] = ffl
        fring[b, 0] = fix - fix0
        fring[b, 1] = fiy - fiy0
        fring[b, 2] = fox - fox0
        fring[b, 3] = foy - foy0
        # radial equation in the cage frame: m (r'' - r w^2) = F . e_r + m g cos(theta)
        rdd[b] = (frx * s - fry * c) / mb + r[b] * w * w + g * c
    acc[0] = fix / par[P_MI]
    acc[1] = (fiy - par[P_LOAD]) / par[P_MI]
    acc[2] = (fox - par[P_KO] * xo - par[P_CO] * v[2]) / par[P_MO]
    acc[3] = (foy - par[P_KO] * yo - par[P_CO] * v[3] + par[P_WEIGHT]) / par[P_MO] - g
    return 0


@numba.njit(**KERNEL)
def _near_spall(s, c, lo, hi, cos_wide):
    """Whether a ball at azimuth sine ``s`` and cosine ``c`` is within ``(lo, hi)`` [rad]."""
    if c > cos_wide:
        a = math.atan2(s, c)
        return lo < a < hi
    return False


@numba.njit(inline='always', **KERNEL)
def _log_events(b, t, tan_a, sn, cs, st, fb, old_in, prev_over, ev_kind, ev_ball, ev_time,
                ev_value, ev_count):
    """Append ball ``b``'s events of the step that ended at ``t`` [s] to the event log."""
    cap = ev_kind.shape[0]
    over = cs[b] > 0.0 and abs(sn[b]) < tan_a * cs[b]
    k = ev_count[0]
    if over and not prev_over[b] and sn[b] < 0.0 and k < cap:
        ev_kind[k] = EV_ENTRY
        ev_ball[k] = b
        ev_time[k] = t
        ev_value[k] = 0.0
        ev_count[0] += 1
    prev_over[b] = over
    if over and old_in[b] > 0.0 and fb[b, 0] + fb[b, 1] == 0.0:
        k = ev_count[0]
        if k < cap and st[b, C_TRAIL, 5] == 0.0:
            ev_kind[k] = EV_DISCONNECT
            ev_ball[k] = b
            ev_time[k] = t
            ev_value[k] = 0.0
            ev_count[0] += 1
    for cc in (C_TRAIL, C_FLOOR):
        if st[b, cc, 8] == -1.0:
            k = ev_count[0]
            if k + 1 < cap:
                ev_kind[k] = EV_IMPACT if cc == C_TRAIL else EV_FLOOR
                ev_ball[k] = b
                ev_time[k] = t
                ev_value[k] = st[b, cc, 1]
                ev_kind[k + 1] = EV_MODEL
                ev_ball[k + 1] = b
                ev_time[k + 1] = t
                ev_value[k + 1] = st[b, cc, 0]
                ev_count[0] += 2
            st[b, cc, 8] = 0.0
            if cc == C_TRAIL:
                st[b, cc, 8] = 1e-300  # tracking the peak from here
    if st[b, C_TRAIL, 8] > 0.0:
        f = fb[b, 2]
        if f > st[b, C_TRAIL, 8]:
            st[b, C_TRAIL, 8] = f
        elif f < 0.5 * st[b, C_TRAIL, 8] or st[b, C_TRAIL, 5] == 0.0:
            k = ev_count[0]
            if k < cap:
                ev_kind[k] = EV_PEAK
                ev_ball[k] = b
                ev_time[k] = t
                ev_value[k] = st[b, C_TRAIL, 8]
                ev_count[0] += 1
            st[b, C_TRAIL, 8] = 0.0


@numba.njit(**KERNEL)
def _quiet_cells(th, nb, lo, hi, cell_turn):
    """
    Cells of ``cell_turn`` [rad] each before any ball can enter the window ``(lo, hi)``.

    0 when a ball is in the window (or within two cells of it). A ball beyond the
    window has left the spall, so its spall contacts were reset as it passed.
    """
    gap = 2.0 * math.pi
    for b in range(nb):
        a = (th[b] + math.pi) % (2.0 * math.pi) - math.pi
        if lo - 2.0 * cell_turn <= a <= hi:
            return 0
        d = lo - a if a < lo else lo - a + 2.0 * math.pi
        if d < gap:
            gap = d
    return max(int(gap / cell_turn) - 2, 0)


@numba.njit(**KERNEL)
def _in_free_flight(b, q, v, r, rd, sn, cs, w, par, st, fb, cell_dt):
    """
    Whether ball ``b`` flies over the spall and cannot touch anything for four cells.

    True when it has no contact now (all its forces zero, no spall contact open) and
    every gap (inner race, both edges, floor), closing at its present rate for four
    cells, stays above ``FLIGHT_MARGIN`` [m].
    """
    if fb[b, 0] != 0.0 or fb[b, 1] != 0.0 or fb[b, 2] != 0.0 or fb[b, 3] != 0.0:
        return False
    if st[b, 0, 5] != 0.0 or st[b, 1, 5] != 0.0 or st[b, 2, 5] != 0.0:
        return False
    rb = par[P_RB]
    re = par[P_RE]
    px, py, vx, vy = _ball_motion(r[b], rd[b], sn[b], cs[b], w)
    horizon = 4.0 * cell_dt
    # inner race: the gap opens with the ball's speed away from the ring
    dx = px - q[0]
    dy = py - q[1]
    dist = math.sqrt(dx * dx + dy * dy)
    rate = ((vx - v[0]) * dx + (vy - v[1]) * dy) / dist
    if dist - (par[P_RIR] + rb) + min(rate, 0.0) * horizon < FLIGHT_MARGIN:
        return False
    dx = px - q[2]
    dy = py - q[3]
    if -dy <= 0.0 or abs(dx) >= par[P_SIN_A] / par[P_COS_A] * (-dy):
        return False  # not over the spall
    dist = math.sqrt(dx * dx + dy * dy)
    rate = -((vx - v[2]) * dx + (vy - v[3]) * dy) / dist
    if par[P_ROR] + par[P_DEPTH] - (dist + rb) + min(rate, 0.0) * horizon < FLIGHT_MARGIN:
        return False
    redge = par[P_ROR] + re
    for sgn in (-1.0, 1.0):
        ux = px - (q[2] + sgn * redge * par[P_SIN_A])
        uy = py - (q[3] - redge * par[P_COS_A])
        de = math.sqrt(ux * ux + uy * uy)
        rate = ((vx - v[2]) * ux + (vy - v[3]) * uy) / de
        if de - (rb + re) + min(rate, 0.0) * horizon < FLIGHT_MARGIN:
            return False
    return True


@numba.njit(**KERNEL)
def _slow_part(fring, fast, par, out):
    """Ring accelerations due to the balls not in ``fast`` alone [m/s^2], into ``out``."""
    for i in range(4):
        out[i] = 0.0
    for b in range(fring.shape[0]):
        if not fast[b]:
            for i in range(4):
                out[i] += fring[b, i]
    out[0] /= par[P_MI]
    out[1] /= par[P_MI]
    out[2] /= par[P_MO]
    out[3] /= par[P_MO]


@numba.njit(**KERNEL)
def run_cells(n_cells, cell_dt, n_sub, n_coarse, t0, q, v, a, r, rd, rdd, th, sn, cs, w, par,
              st, fb, fring, out, ev_kind, ev_ball, ev_time, ev_value, ev_count, fine_count,
              cell0, work, flags, index, multirate):
    """
    Advance the model by ``n_cells`` cells; write each cell's mean vertical ring acceleration.

    Returns the time at the end. Events are appended to the ev_* arrays from
    ev_count[0] on (the arrays must be large enough; the caller drains them).
    sn, cs carry the sines and cosines of the azimuths between calls, re-anchored on
    the azimuths every 512 cells counted from cell0, so results do not depend on how
    a run is cut into calls. ``fring`` holds each ball's force on the rings at the
    last evaluation (kept between calls). ``work`` (7 x max(4, n_balls) floats),
    ``flags`` (3 x n_balls booleans) and ``index`` (n_balls integers) are scratch space.

    A cell without a ball near the spall (or in an impact) is ``n_coarse`` velocity
    Verlet steps of the whole system. A cell with one is multi-rate (impulse r-RESPA):
    the balls near the spall and the rings take ``n_sub`` steps of velocity Verlet
    under the fast forces (those balls' contacts, the pedestal, load and gravity),
    while the other balls' contact forces, evaluated at the cell's ends, kick the
    rings and those balls by half a cell at each end.
    """
    nb = int(par[P_N_BALLS])
    alpha = par[P_ALPHA]
    lo = -alpha - par[P_PRE]
    hi = alpha + par[P_POST]
    spall = par[P_SPALL] > 0.0
    t = t0
    # scratch space comes from the caller: no allocation, no reference counting here
    prev_over = flags[0]
    every = flags[1]
    fast = flags[2]
    vp = work[0, :4]
    a_new = work[1, :4]
    a_slow = work[2, :4]
    a_fast = work[3, :4]
    rdp = work[4]
    rdd_new = work[5]
    old_in = work[6]
    idx = index
    for b in range(nb):
        every[b] = True
        fast[b] = False
    for b in range(nb):
        aa = (th[b] + math.pi) % (2.0 * math.pi) - math.pi
        prev_over[b] = spall and (-alpha < aa < alpha)
    cos_wide = math.cos(min(max(-lo, hi), math.pi))
    tan_a = math.tan(alpha)
    half = 0.5 * cell_dt
    # the balls next to the one at the spall share the load it sheds: they step with it
    cos_neighbours = math.cos(1.1 * 2.0 * math.pi / nb)
    # the cage turns the balls by w dt a step: rotate sine and cosine, no trigonometry
    cell_c = math.cos(w * cell_dt)
    cell_s = math.sin(w * cell_dt)
    coarse_c = math.cos(w * cell_dt / n_coarse)
    coarse_s = math.sin(w * cell_dt / n_coarse)
    fine_c = math.cos(w * cell_dt / n_sub)
    fine_s = math.sin(w * cell_dt / n_sub)
    # cells left before any ball can reach the spall's window (no check needed till then)
    quiet = 0
    cell_turn = w * cell_dt
    for cell in range(n_cells):
        fine = False
        if spall and quiet > 0:
            quiet -= 1
        elif spall:
            for b in range(nb):
                fast[b] = (_near_spall(sn[b], cs[b], lo, hi, cos_wide) and
                           not (multirate and
                                _in_free_flight(b, q, v, r, rd, sn, cs, w, par, st, fb,
                                                cell_dt))) or \
                    st[b, 0, 0] != 0.0 or st[b, 1, 0] != 0.0 or st[b, 2, 0] != 0.0
                if fast[b]:
                    fine = True
            if fine:
                for b in range(nb):
                    if cs[b] > cos_neighbours or not multirate:
                        fast[b] = True
            elif cell_turn > 0.0:
                quiet = _quiet_cells(th, nb, lo, hi, cell_turn)
        v_start = v[3]
        if not fine:
            dt = cell_dt / n_coarse
            rot_c = coarse_c
            rot_s = coarse_s
            h2 = 0.5 * dt * dt
            for _ in range(n_coarse):
                for i in range(4):
                    q[i] += v[i] * dt + a[i] * h2
                for b in range(nb):
                    r[b] += rd[b] * dt + rdd[b] * h2
                    _turn(b, th, sn, cs, w * dt, rot_c, rot_s)
                for i in range(4):
                    vp[i] = v[i] + a[i] * dt
                for b in range(nb):
                    rdp[b] = rd[b] + rdd[b] * dt
                _forces(q, vp, r, rdp, sn, cs, w, par, st, a_new, rdd_new, fb, dt, True,
                        every, fring)
                for i in range(4):
                    v[i] += 0.5 * (a[i] + a_new[i]) * dt
                    a[i] = a_new[i]
                for b in range(nb):
                    rd[b] += 0.5 * (rdd[b] + rdd_new[b]) * dt
                    rdd[b] = rdd_new[b]
                t += dt
        else:
            fine_count[0] += 1
            dt = cell_dt / n_sub
            rot_c = fine_c
            rot_s = fine_s
            h2 = 0.5 * dt * dt
            # split the accelerations of the last evaluation into slow and fast parts
            _slow_part(fring, fast, par, a_slow)
            for i in range(4):
                a_fast[i] = a[i] - a_slow[i]
                v[i] += half * a_slow[i]                 # opening kick of the slow forces
            for b in range(nb):
                if not fast[b]:
                    rd[b] += half * rdd[b]
            nf = 0
            for b in range(nb):
                if fast[b]:
                    idx[nf] = b
                    nf += 1
            for k in range(n_sub):
                last = k == n_sub - 1
                for i in range(4):
                    q[i] += v[i] * dt + a_fast[i] * h2
                for j in range(nf):
                    b = idx[j]
                    r[b] += rd[b] * dt + rdd[b] * h2
                    rdp[b] = rd[b] + rdd[b] * dt
                    _turn(b, th, sn, cs, w * dt, rot_c, rot_s)
                    old_in[b] = fb[b, 0] + fb[b, 1]
                if last:
                    # the other balls drift the whole cell between their kicks
                    for b in range(nb):
                        if not fast[b]:
                            r[b] += rd[b] * cell_dt
                            rdp[b] = rd[b] + half * rdd[b]
                            _turn(b, th, sn, cs, w * cell_dt, cell_c, cell_s)
                for i in range(4):
                    vp[i] = v[i] + a_fast[i] * dt
                    if last:
                        vp[i] += half * a_slow[i]
                _forces(q, vp, r, rdp, sn, cs, w, par, st, a_new, rdd_new, fb, dt, True,
                        every if last else fast, fring)
                if last:
                    _slow_part(fring, fast, par, a_slow)
                    for i in range(4):
                        a_new[i] -= a_slow[i]
                for i in range(4):
                    v[i] += 0.5 * (a_fast[i] + a_new[i]) * dt
                    a_fast[i] = a_new[i]
                for b in range(nb):
                    if fast[b]:
                        rd[b] += 0.5 * (rdd[b] + rdd_new[b]) * dt
                        rdd[b] = rdd_new[b]
                t += dt
                for j in range(nf):
                    _log_events(idx[j], t, tan_a, sn, cs, st, fb, old_in, prev_over, ev_kind,
                                ev_ball, ev_time, ev_value, ev_count)
            for i in range(4):
                v[i] += half * a_slow[i]                 # closing kick
                a[i] = a_fast[i] + a_slow[i]
            for b in range(nb):
                if not fast[b]:
                    rd[b] += half * rdd_new[b]
                    rdd[b] = rdd_new[b]
        out[cell] = (v[3] - v_start) / cell_dt
        if (cell0 + cell) % 512 == 511:
            # re-anchor the rotated sines and cosines on the azimuths (no drift)
            for b in range(nb):
                sn[b] = math.sin(th[b])
                cs[b] = math.cos(th[b])
    return t


@numba.njit(cache=True)
def static_residual(x, th, w, par, st, fb):
    """Accelerations for positions ``x = [xi, yi, xo, yo, r_0..r_N-1]`` at rest."""
    nb = int(par[P_N_BALLS])
    q = x[:4].copy()
    r = x[4:].copy()
    v = np.zeros(4)
    rd = np.zeros(nb)
    acc = np.empty(4)
    rdd = np.empty(nb)
    _forces(q, v, r, rd, np.sin(th), np.cos(th), w, par, st, acc, rdd, fb, 1.0, False,
            np.ones(nb, dtype=np.bool_), np.empty((nb, 4)))
    out = np.empty(4 + nb)
    out[:4] = acc
    out[4:] = rdd
    return out


@dataclass(frozen=True)
class ModelEvent:
    """
    One event logged by the general model.

    :param kind: one of ``entry``, ``disconnect``, ``impact``, ``peak``, ``floor``, ``model``.
    :param ball: ball index.
    :param time: simulation time [s].
    :param value: impact speed [m/s] (impact, floor), force [N] (peak), 1 or 2 (model).
    """

    kind: str
    ball: int
    time: float
    value: float


class GeneralModel:
    """
    The general multi-body model, advanced cell by cell.

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: total radial load carried by the balls [N].
    :param width: spall width, the distance between the edges' centres [m]; 0 for none.
    :param cell_dt: length of one output cell [s].
    :param n_sub: steps per cell near the spall or during an impact.
    :param n_coarse: steps per cell elsewhere.
    :param start_azimuth: azimuth of ball 0 at t = 0 [rad]; by default half a ball
        spacing before the spall, so that two balls straddle the load-zone centre.
    :param multirate: near the spall, step only the balls there (and their
        neighbours) finely; False steps all of them finely (the slower reference). Only
        with ``n_coarse`` 1: the other balls drift a whole cell between their kicks, and a
        cell that needs two coarse steps (25.6 kHz output) is too long a step for them
        (the model diverged within 10 ms).
    """

    def __init__(self, bearing: Bearing, shaft_hz: float, radial_load: float, width: float,
                 cell_dt: float = 1.0 / 204800.0, n_sub: int = 8, n_coarse: int = 1,
                 start_azimuth: float | None = None, multirate: bool = True) -> None:
        if not (cell_dt > 0.0 and math.isfinite(cell_dt)):
            raise ValueError(f'cell_dt must be a positive number of seconds, got {cell_dt!r}')
        if int(n_sub) < 1 or int(n_coarse) < 1:
            raise ValueError(f'n_sub and n_coarse must be at least 1, got {n_sub!r}, '
                             f'{n_coarse!r}')
        if not (width >= 0.0 and math.isfinite(width)):
            raise ValueError(f'spall width must be a non-negative number of metres, '
                             f'got {width!r}')
        self.bearing = bearing
        self.cell_dt = float(cell_dt)
        self.n_sub = int(n_sub)
        self.n_coarse = int(n_coarse)
        self.multirate = bool(multirate)
        self.width = float(width)
        nb = bearing.n_balls
        self._par = np.zeros(N_PARAMS)
        self.time = 0.0
        self.q = np.zeros(4)
        self.v = np.zeros(4)
        self.a = np.zeros(4)
        self.r = np.zeros(nb)
        self.rd = np.zeros(nb)
        self.rdd = np.zeros(nb)
        if start_azimuth is None:
            start_azimuth = -math.pi / nb
        self.th = start_azimuth + 2.0 * math.pi * np.arange(nb) / nb
        self.sn = np.sin(self.th)
        self.cs = np.cos(self.th)
        self.st = np.zeros((nb, 3, 9))
        self.fb = np.zeros((nb, 4))
        self.fring = np.zeros((nb, 4))   # each ball's force on the rings [N]
        self._work = np.zeros((7, max(4, nb)))          # the kernel's scratch space
        self._flags = np.zeros((3, nb), dtype=np.bool_)
        self._index = np.zeros(nb, dtype=np.int64)
        self._ev_kind = np.zeros(4096, dtype=np.int64)
        self._ev_ball = np.zeros(4096, dtype=np.int64)
        self._ev_time = np.zeros(4096)
        self._ev_value = np.zeros(4096)
        self._ev_count = np.zeros(1, dtype=np.int64)
        self._fine = np.zeros(1, dtype=np.int64)
        self.cells_run = 0
        self.radial_load = float(radial_load)
        self.shaft_hz = float(shaft_hz)
        self._set_parameters()
        self._equilibrate()

    # ------------------------------------------------------------------ set-up
    def _set_parameters(self) -> None:
        b = self.bearing
        p = self._par
        p[P_N_BALLS] = b.n_balls
        p[P_RB] = b.ball_radius
        p[P_RIR] = (b.pitch_diameter - b.ball_diameter - b.clearance / 2.0) / 2.0
        p[P_ROR] = b.outer_raceway_radius
        p[P_MB] = b.ball_mass
        p[P_MI] = b.inner_mass
        p[P_MO] = b.outer_mass
        p[P_KO] = b.pedestal_stiffness
        p[P_CO] = b.pedestal_damping
        p[P_G] = b.gravity
        p[P_KI] = b.inner_contact_stiffness
        p[P_KOC] = b.outer_contact_stiffness
        p[P_N] = b.contact_exponent
        p[P_C] = b.contact_damping(self.radial_load)
        p[P_LOAD] = self.radial_load
        p[P_W0] = b.cage_speed(self.shaft_hz)
        p[P_RE] = b.edge_radius
        p[P_DEPTH] = b.spall_depth
        p[P_VPL] = b.plastic_impact_speed
        p[P_E] = b.restitution
        p[P_SPALL] = 1.0 if self.width > 0.0 else 0.0
        chord = self.width / (2.0 * (b.outer_raceway_radius + b.edge_radius))
        p[P_ALPHA] = math.asin(min(chord, 1.0))
        p[P_SIN_A] = math.sin(p[P_ALPHA])
        p[P_COS_A] = math.cos(p[P_ALPHA])
        w = p[P_W0]
        p[P_PRE] = w * FINE_BEFORE + 0.01 * p[P_ALPHA]
        p[P_POST] = w * FINE_AFTER + 0.01 * p[P_ALPHA]
        # static load the pedestal carries: the radial load, the outer ring and the balls
        p[P_WEIGHT] = self.radial_load + (b.outer_mass + b.n_balls * b.ball_mass) * b.gravity

    def _equilibrate(self) -> None:
        """Put rings and balls in static equilibrium (Eq. 15-16 and 30) at the start azimuths."""
        b = self.bearing
        nb = b.n_balls
        w = self._par[P_W0]
        r_lo = self._par[P_RIR] + b.ball_radius - 1e-4
        r_hi = self._par[P_ROR] - b.ball_radius + 1e-4

        def balls_at_rest(rings: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            # each ball's radial force falls monotonically with its radius: bisect all at once
            lo = np.full(nb, r_lo)
            hi = np.full(nb, r_hi)
            x = np.empty(4 + nb)
            x[:4] = rings
            for _ in range(80):
                x[4:] = 0.5 * (lo + hi)
                push = static_residual(x, self.th, w, self._par, self.st, self.fb)[4:]
                out = push > 0.0
                lo = np.where(out, x[4:], lo)
                hi = np.where(out, hi, x[4:])
            x[4:] = 0.5 * (lo + hi)
            return x

        def rings_residual(z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
            x = balls_at_rest(z * 1e-6)
            return static_residual(x, self.th, w, self._par, self.st, self.fb)[:4]

        dist = b.load_distribution(self.radial_load)
        guess = np.array([0.0, -dist.ring_approach, 0.0, 0.0]) * 1e6
        sol = root(rings_residual, guess, method='hybr', options={'xtol': 1e-12})
        x = balls_at_rest(sol.x * 1e-6)
        res = static_residual(x, self.th, w, self._par, self.st, self.fb)
        if not np.all(np.abs(res[:4]) < 1e-7 * max(1.0, b.gravity)):
            raise RuntimeError(f'static equilibrium not found: {sol.message}')
        self.q[:] = x[:4]
        self.r[:] = x[4:]
        self.v[:] = 0.0
        self.rd[:] = 0.0
        acc = np.empty(4)
        rdd = np.empty(nb)
        _forces(self.q, self.v, self.r, self.rd, np.sin(self.th), np.cos(self.th), w,
                self._par, np.zeros_like(self.st),
                acc, rdd, self.fb, self.cell_dt, False, np.ones(nb, dtype=np.bool_), self.fring)
        self.a[:] = acc
        self.rdd[:] = rdd

    # --------------------------------------------------------------- operation
    def set_operating_point(self, shaft_hz: float | None = None,
                            radial_load: float | None = None) -> None:
        """
        Change speed or load from the next cell on (no re-equilibration).

        :param shaft_hz: new shaft speed [Hz].
        :param radial_load: new radial load [N].
        """
        if shaft_hz is not None:
            if not (shaft_hz > 0.0 and math.isfinite(shaft_hz)):
                raise ValueError(f'shaft speed must be positive, got {shaft_hz!r}')
            self.shaft_hz = float(shaft_hz)
        if radial_load is not None:
            if not (radial_load > 0.0 and math.isfinite(radial_load)):
                raise ValueError(f'radial load must be positive, got {radial_load!r}')
            self.radial_load = float(radial_load)
        self._set_parameters()

    def set_width(self, width: float) -> None:
        """
        Change the spall width from the next cell on.

        :param width: distance between the edges' centres [m]; 0 removes the spall.
        """
        if not (width >= 0.0 and math.isfinite(width)):
            raise ValueError(f'spall width must be a non-negative number of metres, '
                             f'got {width!r}')
        self.width = float(width)
        self._set_parameters()

    def run(self, n_cells: int) -> npt.NDArray[np.float64]:
        """
        Advance ``n_cells`` cells.

        :param n_cells: number of cells of ``cell_dt`` seconds.
        :returns: the outer ring's vertical acceleration averaged over each cell [m/s^2].
        """
        out = np.empty(int(n_cells))
        done = 0
        chunk = 2048
        while done < n_cells:
            m = min(chunk, n_cells - done)
            if self._ev_count[0] > self._ev_kind.shape[0] - 256:
                self._compact_events()
            self.time = run_cells(m, self.cell_dt, self.n_sub, self.n_coarse, self.time,
                                  self.q, self.v,
                                  self.a, self.r, self.rd, self.rdd, self.th, self.sn,
                                  self.cs, self._par[P_W0], self._par, self.st, self.fb,
                                  self.fring,
                                  out[done:done + m], self._ev_kind, self._ev_ball,
                                  self._ev_time, self._ev_value, self._ev_count, self._fine,
                                  self.cells_run + done, self._work, self._flags,
                                  self._index, self.multirate and self.n_coarse == 1)
            done += m
        self.cells_run += int(n_cells)
        return out

    def _compact_events(self) -> None:
        # nobody drained the log: keep the newest half, so memory stays constant
        n = int(self._ev_count[0])
        keep = n // 2
        for name in ('_ev_kind', '_ev_ball', '_ev_time', '_ev_value'):
            arr = getattr(self, name)
            arr[:keep] = arr[n - keep:n]
        self._ev_count[0] = keep

    def drain_events(self) -> list[ModelEvent]:
        """
        Return and forget the events logged since the last call.

        :returns: events in time order.
        """
        n = int(self._ev_count[0])
        events = [ModelEvent(EVENT_NAMES[int(k)], int(b), float(t), float(val))
                  for k, b, t, val in zip(self._ev_kind[:n], self._ev_ball[:n],
                                          self._ev_time[:n], self._ev_value[:n])]
        self._ev_count[0] = 0
        return events

    @property
    def fine_fraction(self) -> float:
        """Share of the cells run with fine steps [1]."""
        return float(self._fine[0]) / max(self.cells_run, 1)

    def ring_forces(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """
        Net ball contact force on each ring at the current state.

        :returns: ``(on_inner, on_outer)``, each (horizontal, vertical) [N].
        """
        acc = np.empty(4)
        rdd = np.empty(self.bearing.n_balls)
        fb = np.empty_like(self.fb)
        _forces(self.q, self.v, self.r, self.rd, np.sin(self.th), np.cos(self.th),
                self._par[P_W0], self._par, self.st.copy(), acc, rdd, fb, self.cell_dt, False,
                np.ones(self.bearing.n_balls, dtype=np.bool_), np.empty_like(self.fring))
        p = self._par
        on_inner = np.array([acc[0] * p[P_MI], acc[1] * p[P_MI] + p[P_LOAD]])
        on_outer = np.array([acc[2] * p[P_MO] + p[P_KO] * self.q[2] + p[P_CO] * self.v[2],
                             (acc[3] + p[P_G]) * p[P_MO] + p[P_KO] * self.q[3]
                             + p[P_CO] * self.v[3] - p[P_WEIGHT]])
        return on_inner, on_outer

    def contact_forces(self) -> npt.NDArray[np.float64]:
        """
        Contact forces of every ball at the current step.

        :returns: array (n_balls, 4): inner race, outer race or leading edge, trailing
            edge, floor [N].
        """
        return self.fb.copy()
