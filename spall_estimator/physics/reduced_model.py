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
Reduced outer-ring response model of Sect. 2.3 (Eq. 26-38).

The rings move vertically (Eq. 26) on the Hertz springs of the loaded balls
(Eq. 27-28, every ball of the static load distribution, not only the two
peripheral ones, so heavier loads work too) and the pedestal. The central
ball is not a body: its force follows the closed-form trajectory, a step
response in three parts:

1. rotation about the leading edge, ``F_ce = k_RE-i δ_i(t)^n`` (Eq. 29) until
   the disconnection time ``t_dis`` (Eq. 4);
2. free flight, ``F_ce = 0``, for the time-to-impact of the polar model
   (Eq. 24-25, with the leading edge on the raceway as in ``polar-exact``);
3. the impact along ``n̂`` (Eq. 31-38): a ball and the outer ring in one
   direction, impact speed ``Ṙ_imp · n̂`` (Eq. 35), with the law the hybrid
   model of Sect. 3 picks at that speed: the elastic Lankarani-Nikravesh law
   (Eq. 34) below Love's ``1e-5 c_0``, the indenting one (Eq. 54-58) above,
   until the ball separates;

then the ball rolls out over the trailing edge, modelled as the mirror image of
part 1 (the central load returns as it left). Integrated with velocity Verlet,
compiled with numba.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numba
import numpy as np
import numpy.typing as npt

from spall_estimator.physics import closed_form as cf
from spall_estimator.physics.bearing import Bearing


@dataclass(frozen=True)
class ReducedPassage:
    """
    One passage computed by the reduced model.

    :param dt: integration step [s].
    :param velocity: outer ring vertical velocity at every step from t = 0 [m/s].
    :param acceleration: outer ring vertical acceleration at every step [m/s^2].
    :param t_disconnect: B, from the ball's arrival at the leading edge [s].
    :param t_impact: C [s].
    :param t_separate: end of the impact [s].
    :param impact_speed: ``δ̇⁽⁻⁾`` [m/s].
    :param normal: impact direction ``n̂`` as (horizontal, vertical up) [1].
    """

    dt: float
    velocity: npt.NDArray[np.float64]
    acceleration: npt.NDArray[np.float64]
    t_disconnect: float
    t_impact: float
    t_separate: float
    impact_speed: float
    normal: tuple[float, float]

    @property
    def duration(self) -> float:
        """Length of the computed response [s]."""
        return self.dt * (len(self.velocity) - 1)


@numba.njit(cache=True)
def _integrate(n_steps, dt, par, cos_psi, defl0, out_v, out_a):
    # par: 0 mi, 1 mo, 2 ko, 3 co, 4 ke, 5 n, 6 c, 7 ki, 8 delta, 9 R, 10 v_t, 11 t_dis,
    #      12 t_imp, 13 v_imp, 14 n_v, 15 mb, 16 koc, 17 e, 18 a_n (ball accel along n), 19 Fr,
    #      20 plastic (1: the impact indents, Eq. 54-58; 0: elastic, Eq. 34)
    mi, mo, ko, co, ke, n, cd, ki = par[0], par[1], par[2], par[3], par[4], par[5], par[6], par[7]
    delta, rb, vt, t_dis, t_imp = par[8], par[9], par[10], par[11], par[12]
    v_imp, n_v, mb, koc, e, a_n = par[13], par[14], par[15], par[16], par[17], par[18]
    t_c = t_dis + t_imp
    xi = 0.0
    vi = 0.0
    xo = 0.0
    vo = 0.0
    sb = 0.0
    vb = v_imp
    phase = 0  # 0 rolling in, 1 flight, 2 impact, 3 rolling out
    t_sep = -1.0
    plastic = par[20] > 0.0
    xo_c = 0.0
    d_max = 0.0
    unloading = False
    nb = cos_psi.shape[0]

    def central(tb):
        arg = vt * tb / rb
        if arg >= 1.0:
            return 0.0
        di = delta - rb * (1.0 - math.sqrt(1.0 - arg * arg))
        if di <= 0.0:
            return 0.0
        return ki * di * math.sqrt(di) if n == 1.5 else ki * di ** n

    static_c = ki * delta ** n
    ai = 0.0
    ao = 0.0
    ab = 0.0
    t = 0.0
    for step in range(n_steps):
        # forces at the current state
        fsum = 0.0
        for j in range(nb):
            d = defl0[j] + (xo - xi) * cos_psi[j]
            if d > 0.0:
                f = ke * d ** n + cd * (vo - vi) * cos_psi[j]
                if f > 0.0:
                    fsum += f * cos_psi[j]
        if phase == 0:
            fce = central(t)
            if t >= t_dis:
                phase = 1
                fce = 0.0
        elif phase == 1:
            fce = 0.0
            if t >= t_c:
                phase = 2
                xo_c = xo  # the ring's position at the impact's start
        else:
            fce = 0.0
        fn = 0.0
        if phase == 2:
            dimp = sb - (xo - xo_c) * n_v
            rate = vb - vo * n_v
            d_p = (1.0 - e * e) * d_max if (plastic and unloading) else 0.0
            if dimp > d_p:
                if not plastic:
                    fn = koc * dimp ** n * (1.0 + 3.0 * (1.0 - e * e) * rate / (4.0 * v_imp))
                elif not unloading and rate >= 0.0:
                    d_max = max(d_max, dimp)
                    fn = koc * dimp ** n
                else:
                    unloading = True
                    d_p = (1.0 - e * e) * d_max
                    fn = koc * d_max ** n * ((dimp - d_p) / (d_max - d_p)) ** n
                if fn < 0.0:
                    fn = 0.0
            elif t > t_c + 2.0 * dt:
                phase = 3
                t_sep = t
        if phase == 3:
            tb = t_dis - (t - t_sep)
            fce = central(tb) if tb > 0.0 else static_c
        ai = (fsum + fce - par[19]) / mi
        ao = (-ko * xo - co * vo + par[19] - fsum - fce + fn * n_v) / mo
        ab = -fn / mb + a_n
        out_v[step] = vo
        out_a[step] = ao
        # velocity Verlet with the damping terms taken at the predicted velocity
        xi += vi * dt + 0.5 * ai * dt * dt
        xo += vo * dt + 0.5 * ao * dt * dt
        vi += ai * dt
        vo += ao * dt
        if phase == 2:
            sb += vb * dt + 0.5 * ab * dt * dt
            vb += ab * dt
        t += dt
    return t_sep


def passage(bearing: Bearing, shaft_hz: float, radial_load: float, width: float,
            duration: float, dt: float = 0.25e-6) -> ReducedPassage:
    """
    Outer ring response to one ball passing a spall, from the ball's arrival at the edge.

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param width: spall width [m], at least the lower bound of Eq. 14.
    :param duration: length of the response to compute [s].
    :param dt: integration step [s].
    :returns: the response and its event times.
    :raises ValueError: if the width is outside the polar model's domain.
    """
    kin = cf.kinematics(bearing, shaft_hz, radial_load)
    dist = bearing.load_distribution(radial_load)
    t_dis = kin.disconnection_time()
    t_imp = float(cf.tti_from_width(bearing, width, shaft_hz, radial_load, 'polar-exact'))
    # impact geometry (Eq. 31-33, 35) in the polar frame: (sin, cos) axes, cos towards the spall
    psi_dis, r0, rdot0 = kin._polar_setup(width, exact=True)
    ex, ey, reach = kin.trailing_edge(width, exact=True)
    w = kin.cage_speed
    r_imp = kin._polar_radius(t_imp, psi_dis, r0, rdot0)
    h = 1e-9
    rdot = (kin._polar_radius(t_imp + h, psi_dis, r0, rdot0)
            - kin._polar_radius(t_imp - h, psi_dis, r0, rdot0)) / (2.0 * h)
    psi = w * t_imp - psi_dis
    pos = np.array([r_imp * math.sin(psi), r_imp * math.cos(psi)])
    vel = np.array([rdot * math.sin(psi) + r_imp * w * math.cos(psi),
                    rdot * math.cos(psi) - r_imp * w * math.sin(psi)])
    normal = (np.array([ex, ey]) - pos) / reach
    v_imp = float(vel @ normal)
    radial = pos / r_imp
    a_out = r_imp * w * w + bearing.gravity * math.cos(psi)
    a_n = float(a_out * (radial @ normal))
    n_vertical = -float(normal[1])  # the polar frame's cos axis points down
    cos_psi = np.cos(dist.azimuths[1:])
    # deflection of ball j as the rings approach: delta_r cos psi - C_d/2 (Eq. 15, 28)
    defl0 = dist.ring_approach * cos_psi - bearing.clearance / 2.0
    par = np.array([
        bearing.inner_mass, bearing.outer_mass, bearing.pedestal_stiffness,
        bearing.pedestal_damping, bearing.equivalent_stiffness, bearing.contact_exponent,
        bearing.contact_damping(radial_load), bearing.inner_contact_stiffness, kin.delta,
        bearing.ball_radius, kin.tangential_speed, t_dis, t_imp, v_imp, n_vertical,
        bearing.ball_mass, bearing.outer_contact_stiffness, bearing.restitution, a_n,
        radial_load, 1.0 if v_imp > bearing.plastic_impact_speed else 0.0])
    n_steps = int(math.ceil(duration / dt)) + 1
    out_v = np.empty(n_steps)
    out_a = np.empty(n_steps)
    t_sep = _integrate(n_steps, dt, par, cos_psi, defl0, out_v, out_a)
    return ReducedPassage(dt=dt, velocity=out_v, acceleration=out_a, t_disconnect=t_dis,
                          t_impact=t_dis + t_imp, t_separate=float(t_sep),
                          impact_speed=v_imp, normal=(float(normal[0]), n_vertical))
