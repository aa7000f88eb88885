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
Closed-form model of the spall-ball interaction (Eq. 1-14, 21-25, 45-46).

Every function takes the bearing, the shaft speed in Hz and the radial load
in N explicitly, accepts scalars or numpy arrays of times or widths, and
returns floats for scalar input and arrays otherwise. Times are in seconds,
widths and lengths in metres.

Methods that turn a time-to-impact ``t_imp`` (B to C) into a spall width:

``polar`` (default)
    Eq. 21-25: the ball as a point mass in the cage frame, gravity and the
    centrifugal term in polar form; the width needs a root search.
``polar-exact``
    Eq. 22-25 with two corrections that make it the closed form of the general
    model (and of a real race): the leading edge lies on the raceway circle as
    Eq. 32 places the trailing one, so the disconnection azimuth follows from the
    triangle bearing centre, edge centre, ball centre instead of Eq. 21's flat
    reading (which sets the ball ``R_RE sin α`` too far back); and the ball leaves
    when its whole contact approach, inner plus edge deflection ``δ_r - C_d/2``,
    is spent, not the inner deflection ``δ`` alone, since the edge is as
    compliant as the raceway it belongs to. For the Table 1 bearing it gives
    times about 10-20% shorter than Eq. 21.
``cartesian``
    Eq. 10: flight under constant acceleration ``g + D_p ω_c²/2``.
``cartesian-approx``
    Eq. 11: Eq. 10 with ``R_RE ≫ δ``.
``reference``
    Eq. 12, the load-blind expression widely used in the literature,
    ``Δs = ω_c (D_p + 2R_RE) t``.
``arc``
    The load-blind kinematic arc on the outer raceway, half of Eq. 12.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math
from typing import Callable, Union

import numpy as np
import numpy.typing as npt

from spall_estimator.errors import DomainError
from spall_estimator.physics.bearing import Bearing
from spall_estimator.physics.roots import brentq

ArrayLike = Union[float, npt.ArrayLike]

METHODS: tuple[str, ...] = ('polar', 'polar-exact', 'cartesian', 'cartesian-approx',
                            'reference', 'arc')
LOAD_AWARE_METHODS: tuple[str, ...] = ('polar', 'polar-exact', 'cartesian', 'cartesian-approx')

_XTOL = 1e-16  # absolute tolerance of root searches in time [s] and width [m]
_RTOL = 4.0 * np.finfo(float).eps


@dataclass(frozen=True)
class Kinematics:
    """
    Quantities of one operating point that every closed-form expression needs.

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param cage_speed: ``ω_c`` [rad/s].
    :param delta: ``δ``, central-ball deflection into the inner raceway [m].
    :param ball_radius: ``R_RE`` [m].
    :param tangential_speed: ``ω_c D_p / 2`` [m/s].
    :param flight_acceleration: ``g + D_p ω_c² / 2`` [m/s^2].
    :param delta_total: the central ball's whole contact approach, inner plus outer
        deflection, ``δ_r - C_d/2`` [m].
    """

    bearing: Bearing
    shaft_hz: float
    radial_load: float
    cage_speed: float
    delta: float
    ball_radius: float
    tangential_speed: float
    flight_acceleration: float
    delta_total: float = 0.0

    # ------------------------------------------------------------- Sect. 2.1
    def lower_bound(self) -> float:
        """Eq. 14: ``Δs_min = 2 sqrt(2 R_RE δ)`` [m]."""
        return 2.0 * math.sqrt(2.0 * self.ball_radius * self.delta)

    def disconnection_time(self, exact: bool = True) -> float:
        """Eq. 4 (exact) or Eq. 5 (``R_RE ≫ δ``): time from contact to disconnection [s]."""
        r, d = self.ball_radius, self.delta
        if exact:
            return 2.0 * math.sqrt(d * (2.0 * r - d)) / (2.0 * self.tangential_speed)
        return 2.0 * math.sqrt(2.0 * d * r) / (2.0 * self.tangential_speed)

    def disconnection_state(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """
        Eq. 6-7: ball centre position and velocity at disconnection.

        :returns: ``(R_dis, Ṙ_dis)`` relative to the leading edge, x along the
            outward normal and y along the rolling direction [m], [m/s].
        """
        r, d, v = self.ball_radius, self.delta, self.tangential_speed
        pos = np.array([d - r, math.sqrt(2.0 * d * r)])
        vel = np.array([v * math.sqrt(2.0 * d / r), v])
        return pos, vel

    # ------------------------------------------------------- Cartesian model
    def _vx(self, approx: bool) -> float:
        """Outward speed of the ball at disconnection, Eq. 10 (or Eq. 11) [m/s]."""
        r, d, v = self.ball_radius, self.delta, self.tangential_speed
        if approx:
            return 2.0 * v * math.sqrt(d / (2.0 * r))
        return v * math.sqrt(d * (2.0 * r - d)) / (r - d)

    def _h(self, t: float, approx: bool) -> float:
        d, r = self.delta, self.ball_radius
        return d - r + self._vx(approx) * t + 0.5 * self.flight_acceleration * t * t

    def _cartesian_max_time(self, approx: bool) -> float:
        """Time at which the ball centre falls to the edge level (``h = 0``) [s]."""
        r, d = self.ball_radius, self.delta
        vx = self._vx(approx)
        a = 0.5 * self.flight_acceleration
        c = d - r
        if a == 0.0:
            return -c / vx
        return (-vx + math.sqrt(vx * vx - 4.0 * a * c)) / (2.0 * a)

    def cartesian_width(self, t_imp: float, approx: bool = False) -> float:
        """Eq. 10 (or Eq. 11 with ``approx``): width for a time-to-impact [m]."""
        r, d, v = self.ball_radius, self.delta, self.tangential_speed
        h = self._h(t_imp, approx)
        first = math.sqrt(2.0 * r * d) if approx else math.sqrt(d * (2.0 * r - d))
        return first + v * t_imp + math.sqrt(max(r * r - h * h, 0.0))

    # ----------------------------------------------------------- polar model
    def _polar_setup(self, width: float, exact: bool = False) -> tuple[float, float, float]:
        b = self.bearing
        span = b.pitch_diameter + b.clearance / 2.0 + 2.0 * self.delta
        r0 = span / 2.0                                             # Eq. 23
        rdot0 = self.tangential_speed * math.sqrt(2.0 * self.delta / self.ball_radius)
        if exact:
            # the ball leaves when its whole approach (inner and edge deflection) is spent;
            # until then it is squeezed quasi-statically, so it moves out only as fast as
            # its inner deflection (the share delta / delta_total of the approach) relaxes
            d_tot = self.delta_total
            r0 = (b.pitch_diameter + b.clearance / 2.0) / 2.0 + d_tot
            rdot0 = (self.tangential_speed * math.sqrt(2.0 * d_tot / self.ball_radius)
                     * self.delta / d_tot)
            # leading-edge centre at radius R_or + r_e; at disconnection the ball centre is
            # R_RE + r_e from it and r0 from the bearing centre
            r_edge = b.outer_raceway_radius + b.edge_radius
            reach = self.ball_radius + b.edge_radius
            half = width / (2.0 * r_edge)
            if half >= 1.0:
                raise DomainError(f'spall width {width:g} m is wider than the raceway')
            cos_gap = (r0 * r0 + r_edge * r_edge - reach * reach) / (2.0 * r0 * r_edge)
            psi_dis = math.asin(half) - math.acos(min(cos_gap, 1.0))
            return psi_dis, r0, rdot0
        s = (width - self.lower_bound()) / span
        if s > 1.0:
            raise DomainError(f'spall width {width:g} m is wider than the pitch circle')
        psi_dis = math.asin(s)                                      # Eq. 21
        return psi_dis, r0, rdot0

    def polar_radius(self, t: float, width: float, exact: bool = False) -> float:
        """Eq. 24: radial distance of the ball centre ``t`` seconds after disconnection [m]."""
        psi_dis, r0, rdot0 = self._polar_setup(width, exact)
        return self._polar_radius(t, psi_dis, r0, rdot0)

    def _polar_radius(self, t: float, psi_dis: float, r0: float, rdot0: float) -> float:
        w = self.cage_speed
        g2 = self.bearing.gravity / (2.0 * w * w)
        return ((r0 + g2 * math.cos(psi_dis)) * math.cosh(w * t)
                + (rdot0 / w + g2 * math.sin(psi_dis)) * math.sinh(w * t)
                - g2 * math.cos(w * t - psi_dis))

    def trailing_edge(self, width: float, exact: bool = False) -> tuple[float, float, float]:
        """
        Trailing edge point and the ball-edge distance at impact.

        :param width: spall width [m].
        :param exact: edge centres at ``R_or + r_e`` and reach ``R_RE + r_e`` (the
            general model's geometry) instead of Eq. 32's ``R_or`` and ``R_RE``.
        :returns: ``(E_sin, E_cos, reach)``: the edge's horizontal offset from the spall
            centre and its radial coordinate [m], and the impact distance [m].
        """
        b = self.bearing
        if exact:
            r_e = b.outer_raceway_radius + b.edge_radius
            half = math.asin(min(width / (2.0 * r_e), 1.0))
            return r_e * math.sin(half), r_e * math.cos(half), self.ball_radius + b.edge_radius
        r_or = b.outer_raceway_radius
        return width / 2.0, math.sqrt(r_or * r_or - width * width / 4.0), self.ball_radius

    def polar_tti(self, width: float, exact: bool = False) -> float:
        """
        Eq. 25: first time after disconnection at which the ball meets the trailing edge.

        :param width: spall width [m], at least the lower bound.
        :param exact: use the leading-edge geometry of ``polar-exact``.
        :returns: ``t_imp`` [s]; zero when the ball touches the trailing edge at
            disconnection already.
        :raises DomainError: if the ball falls below the edge level before it
            meets the trailing edge (the width is beyond the model's reach).
        """
        b = self.bearing
        psi_dis, r0, rdot0 = self._polar_setup(width, exact)
        r_or = b.outer_raceway_radius
        ex, ey, reach = self.trailing_edge(width, exact)            # Eq. 32
        w = self.cage_speed
        rr2 = reach * reach

        def gap(t: float) -> float:
            r = self._polar_radius(t, psi_dis, r0, rdot0)
            psi = w * t - psi_dis
            return (ex - r * math.sin(psi)) ** 2 + (ey - r * math.cos(psi)) ** 2 - rr2

        if gap(0.0) <= 0.0:
            return 0.0
        # At the azimuth of the edge the ball centre is radially in line with it and,
        # while it has not fallen below the raceway, closer than R_RE: a sign change.
        t_hi = (psi_dis + math.atan2(ex, ey)) / w
        if gap(t_hi) >= 0.0:
            raise DomainError(
                f'a {width:g} m spall is beyond the polar model: the ball falls past the '
                'trailing edge before it meets it')
        t_imp = brentq(gap, 0.0, t_hi, xtol=_XTOL, rtol=_RTOL, maxiter=200)
        if self._polar_radius(t_imp, psi_dis, r0, rdot0) > r_or:
            raise DomainError(
                f'a {width:g} m spall is beyond the polar model: the ball centre falls '
                'below the raceway before the impact')
        return float(t_imp)

    # ------------------------------------------------------------ Sect. 2.5
    def floor_time(self, depth: float | None = None) -> float:
        """
        Eq. 45: time after disconnection at which the ball reaches the spall floor.

        :param depth: spall depth [m]; the bearing's ``spall_depth`` by default.
        :returns: ``t_d`` [s] (Eq. 46 is its ``R_RE ≫ δ`` form).
        :raises DomainError: if the depth is not larger than ``δ``.
        """
        d_floor = self.bearing.spall_depth if depth is None else float(depth)
        if not d_floor > self.delta:
            raise DomainError(
                f'spall depth {d_floor:g} m must exceed the deflection delta = '
                f'{self.delta:g} m for the ball to fly')
        vx = self._vx(False)
        a = 0.5 * self.flight_acceleration
        c = -(d_floor - self.delta)
        return (-vx + math.sqrt(vx * vx - 4.0 * a * c)) / (2.0 * a)


@lru_cache(maxsize=256)
def kinematics(bearing: Bearing, shaft_hz: float, radial_load: float) -> Kinematics:
    """
    Build the :class:`Kinematics` of an operating point (cached).

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz], positive.
    :param radial_load: radial load [N], positive.
    :returns: the operating point's kinematics.
    :raises ValueError: for a non-positive or non-finite speed or load.
    """
    shaft_hz = float(shaft_hz)
    if not math.isfinite(shaft_hz) or shaft_hz <= 0.0:
        raise DomainError(f'shaft speed must be a positive number of Hz, got {shaft_hz!r}')
    dist = bearing.load_distribution(radial_load)
    w = bearing.cage_speed(shaft_hz)
    return Kinematics(
        bearing=bearing, shaft_hz=shaft_hz, radial_load=float(radial_load), cage_speed=w,
        delta=dist.central_inner_deflection, ball_radius=bearing.ball_radius,
        tangential_speed=w * bearing.pitch_diameter / 2.0,
        flight_acceleration=bearing.gravity + bearing.pitch_diameter * w * w / 2.0,
        delta_total=float(dist.deflections[0]))


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}: use one of {', '.join(METHODS)}")


def _apply(func: Callable[[float], float], values: ArrayLike) -> float | npt.NDArray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0:
        return float(func(float(arr)))
    out = np.empty_like(arr)
    for idx, val in np.ndenumerate(arr):
        out[idx] = func(float(val))
    return out


def width_from_tti(bearing: Bearing, tti: ArrayLike, shaft_hz: float, radial_load: float,
                   method: str = 'polar') -> float | npt.NDArray[np.float64]:
    """
    Spall width for a measured time-to-impact (B to C).

    :param bearing: the bearing.
    :param tti: time-to-impact ``t_imp`` [s], scalar or array, not negative.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param method: one of :data:`METHODS`.
    :returns: spall width ``Δs`` [m], a float for scalar input.
    :raises ValueError: for a negative time, or one the ball never reaches
        (it falls past the edge level first); the message names the bound.
    """
    _check_method(method)
    kin = kinematics(bearing, shaft_hz, radial_load)

    def one(t: float) -> float:
        if not math.isfinite(t) or t < 0.0:
            raise DomainError(f'time-to-impact must be a non-negative number of seconds, '
                              f'got {t!r}')
        if method == 'reference':
            return kin.cage_speed * (bearing.pitch_diameter + bearing.ball_diameter) * t
        if method == 'arc':
            return kin.cage_speed * (bearing.pitch_diameter + bearing.ball_diameter) * t / 2.0
        if method in ('cartesian', 'cartesian-approx'):
            approx = method == 'cartesian-approx'
            t_max = kin._cartesian_max_time(approx)
            if t > t_max:
                raise DomainError(
                    f'time-to-impact {t:g} s exceeds {t_max:g} s, the longest flight of the '
                    f'{method} model (the ball centre reaches the edge level)')
            return kin.cartesian_width(t, approx)
        return _polar_width(kin, t, method == 'polar-exact')

    return _apply(one, tti)


def _polar_width(kin: Kinematics, t: float, exact: bool) -> float:
    lb = kin.lower_bound()
    if t == 0.0:
        return lb
    hi = max(2.0 * kin.cartesian_width(min(t, kin._cartesian_max_time(False))), 2.0 * lb)
    for _ in range(8):
        try:
            if kin.polar_tti(hi, exact) >= t:
                break
        except DomainError as err:
            raise DomainError(
                f'time-to-impact {t:g} s is beyond the polar model: no spall width up to the '
                f'largest it can describe gives so long a flight') from err
        hi *= 1.5
    else:
        raise DomainError(f'time-to-impact {t:g} s is beyond the polar model')
    return float(brentq(lambda w: kin.polar_tti(w, exact) - t, lb, hi, xtol=_XTOL,
                        rtol=_RTOL, maxiter=200))


def tti_from_width(bearing: Bearing, width: ArrayLike, shaft_hz: float, radial_load: float,
                   method: str = 'polar') -> float | npt.NDArray[np.float64]:
    """
    Time-to-impact (B to C) of a spall of a given width.

    :param bearing: the bearing.
    :param width: spall width ``Δs`` [m], scalar or array.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param method: one of :data:`METHODS`.
    :returns: ``t_imp`` [s], a float for scalar input.
    :raises ValueError: for a width below the lower bound of Eq. 14 (load-aware
        methods; the ball never disconnects there), a negative width, or one
        beyond the model's reach; the message names the bound and its value.
    """
    _check_method(method)
    kin = kinematics(bearing, shaft_hz, radial_load)
    lb = kin.lower_bound()

    def one(w: float) -> float:
        if not math.isfinite(w) or w < 0.0:
            raise DomainError(f'spall width must be a non-negative number of metres, got {w!r}')
        if method in ('reference', 'arc'):
            scale = 1.0 if method == 'reference' else 0.5
            return w / (scale * kin.cage_speed * (bearing.pitch_diameter
                                                  + bearing.ball_diameter))
        if w < lb:
            raise DomainError(
                f'spall width {w:g} m is below the lower bound {lb:g} m of Eq. 14: the ball '
                'keeps a dual point contact and never disconnects')
        if method in ('polar', 'polar-exact'):
            return kin.polar_tti(w, method == 'polar-exact')
        approx = method == 'cartesian-approx'
        t_max = kin._cartesian_max_time(approx)
        w_max = kin.cartesian_width(t_max, approx)
        if w > w_max:
            raise DomainError(
                f'spall width {w:g} m exceeds {w_max:g} m, the widest the {method} model '
                'describes (the ball centre reaches the edge level first)')
        w0 = kin.cartesian_width(0.0, approx)
        if w <= w0:
            return 0.0
        return float(brentq(lambda t: kin.cartesian_width(t, approx) - w, 0.0, t_max,
                            xtol=_XTOL, rtol=_RTOL, maxiter=200))

    return _apply(one, width)


def lower_bound(bearing: Bearing, shaft_hz: float, radial_load: float) -> float:
    """
    Narrowest spall in which the ball disconnects, Eq. 14.

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz] (the bound does not depend on it).
    :param radial_load: radial load [N].
    :returns: ``2 sqrt(2 R_RE δ)`` [m].
    """
    return kinematics(bearing, shaft_hz, radial_load).lower_bound()


def disconnection_time(bearing: Bearing, shaft_hz: float, radial_load: float,
                       exact: bool = True) -> float:
    """
    Time from the ball's first contact with the leading edge to its disconnection.

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param exact: Eq. 4 if true, else Eq. 5.
    :returns: ``t_dis`` [s].
    """
    return kinematics(bearing, shaft_hz, radial_load).disconnection_time(exact)


def floor_time(bearing: Bearing, shaft_hz: float, radial_load: float,
               depth: float | None = None) -> float:
    """
    Time after disconnection at which the flying ball reaches the spall floor (Eq. 45).

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param depth: spall depth [m]; the bearing's ``spall_depth`` by default.
    :returns: ``t_d`` [s].
    """
    return kinematics(bearing, shaft_hz, radial_load).floor_time(depth)


def floor_limit(bearing: Bearing, shaft_hz: float, radial_load: float,
                depth: float | None = None, method: str = 'cartesian') -> float:
    """
    Widest spall whose trailing edge the ball meets before the floor (Eq. 45-46).

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param depth: spall depth [m]; the bearing's ``spall_depth`` by default.
    :param method: width expression evaluated at ``t_d``; the paper uses Eq. 10.
    :returns: the width [m].
    """
    t_d = floor_time(bearing, shaft_hz, radial_load, depth)
    return float(width_from_tti(bearing, t_d, shaft_hz, radial_load, method))


def min_edge_acceleration(bearing: Bearing, shaft_hz: float) -> float:
    """
    Eq. 2 at ``t_b = 0``: least acceleration of the ball centre about the edge.

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz].
    :returns: ``D_p² ω_c² / (4 R_RE)`` [m/s^2] (about 39 g for Table 1).
    """
    w = bearing.cage_speed(shaft_hz)
    return bearing.pitch_diameter ** 2 * w * w / (4.0 * bearing.ball_radius)


def tti_to_shaft_angle(tti: ArrayLike, shaft_hz: float) -> float | npt.NDArray[np.float64]:
    """
    Shaft angle turned during a time, as plotted in Fig. 13-14.

    :param tti: time [s].
    :param shaft_hz: shaft speed [Hz].
    :returns: angle [rad].
    """
    arr = np.asarray(tti, dtype=float) * 2.0 * np.pi * shaft_hz
    return float(arr) if arr.ndim == 0 else arr
