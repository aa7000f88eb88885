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
Bearing description and its derived quantities (SI units throughout).

:class:`Bearing` is an immutable record of every Table 1 value of Kogan,
Bortman and Klein (2017) plus the values the paper leaves open. The methods
give the quantities derived from it: cage speed, ball-pass frequency of the
outer race, the equivalent contact stiffness ``k_e``, the static load
distribution of Eq. 15-16 and the contact damping of Eq. 49-53.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import lru_cache
import math

import numpy as np
import numpy.typing as npt

from spall_estimator.errors import ConfigError
from spall_estimator.physics.roots import brentq

#: parameter names of the fields that are not in the ``bearing.*`` block
_PARAM_NAME = {'spall_depth': 'spall.depth', 'edge_radius': 'spall.edge_radius'}


def _param(field_name: str) -> str:
    return _PARAM_NAME.get(field_name, 'bearing.' + field_name)


@dataclass(frozen=True)
class LoadDistribution:
    """
    Static load distribution of a radially loaded bearing (Eq. 15-16).

    :param radial_load: the radial load carried by the balls [N].
    :param ring_approach: ``δ_r``, radial approach of the two rings [m].
    :param azimuths: ``ψ_j`` of every ball measured from the load direction [rad].
    :param deflections: total (inner plus outer) contact deflection of every ball,
        zero for unloaded balls [m].
    :param loads: contact force of every ball [N].
    :param central_inner_deflection: ``δ``, the deflection of the central ball
        (``ψ = 0``) into the inner raceway [m].
    :param central_outer_deflection: the central ball's deflection into the outer
        raceway [m].
    """

    radial_load: float
    ring_approach: float
    azimuths: npt.NDArray[np.float64] = field(repr=False)
    deflections: npt.NDArray[np.float64] = field(repr=False)
    loads: npt.NDArray[np.float64] = field(repr=False)
    central_inner_deflection: float
    central_outer_deflection: float

    @property
    def central_load(self) -> float:
        """Contact force on the central ball [N]."""
        return float(self.loads[0])


@dataclass(frozen=True)
class Bearing:
    """
    A deep-groove ball bearing with an outer-race spall, in SI units.

    Defaults are Table 1 of the paper; values the paper leaves open carry
    stated defaults: steel density 7850 kg/m^3, coefficient of restitution
    0.9, bearing damping factor 1e-5 s (Eq. 49), spall depth 0.5 mm.

    :param pitch_diameter: ``D_p`` [m].
    :param ball_diameter: ``2 R_RE`` [m].
    :param inner_curvature: normalised inner groove curvature [1].
    :param outer_curvature: normalised outer groove curvature [1].
    :param contact_exponent: Hertz exponent ``n`` [1].
    :param friction_coefficient: ball-raceway friction coefficient [1].
    :param clearance: diametral clearance ``C_d`` [m].
    :param n_balls: number of balls ``N_RE`` [1].
    :param elastic_modulus: Young's modulus ``E`` [Pa].
    :param ball_mass: ``m_RE`` [kg].
    :param inner_mass: ``m_i``, mass attached to the inner ring [kg].
    :param outer_mass: ``m_o``, mass attached to the outer ring [kg].
    :param pedestal_stiffness: ``k_o`` [N/m].
    :param pedestal_damping: ``c_o`` [N s/m].
    :param gravity: ``g`` along the load direction [m/s^2].
    :param inner_contact_stiffness: ``k_RE-i`` [N/m^1.5].
    :param outer_contact_stiffness: ``k_RE-o`` [N/m^1.5].
    :param density: steel density ``ρ`` [kg/m^3].
    :param restitution: coefficient of restitution ``e`` [1].
    :param damping_factor: factor of Eq. 49, ``c_B = factor · K`` [s].
    :param spall_depth: depth ``d`` of the spall floor [m].
    :param edge_radius: radius of the rounded spall edges [m].
    :param poisson_ratio: Poisson's ratio ``ν`` of balls and rings [1], used where the
        contact stiffnesses are derived from the geometry (:mod:`.hertz`).
    """

    pitch_diameter: float = 60e-3
    ball_diameter: float = 12e-3
    inner_curvature: float = 0.52
    outer_curvature: float = 0.53
    contact_exponent: float = 1.5
    friction_coefficient: float = 0.16
    clearance: float = 1.5e-5
    n_balls: int = 9
    elastic_modulus: float = 208e9
    ball_mass: float = 6.5e-3
    inner_mass: float = 14.37
    outer_mass: float = 9.5
    pedestal_stiffness: float = 1e6
    pedestal_damping: float = 1e5
    gravity: float = 9.81
    inner_contact_stiffness: float = 3.25e10
    outer_contact_stiffness: float = 2.84e10
    density: float = 7850.0
    restitution: float = 0.9
    damping_factor: float = 1e-5
    spall_depth: float = 0.5e-3
    edge_radius: float = 6e-6
    poisson_ratio: float = 0.3

    def __post_init__(self) -> None:
        """Reject non-physical combinations with a message that names the key."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == 'n_balls':
                if not isinstance(value, int) or value < 3:
                    raise ConfigError(
                        f'bearing.n_balls must be an integer of at least 3, got {value!r}')
                continue
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f'{_param(f.name)} must be a finite number, got {value!r}')
            may_be_zero = f.name in ('clearance', 'pedestal_damping', 'gravity',
                                     'friction_coefficient', 'damping_factor',
                                     'poisson_ratio')
            if value < 0 or (value == 0 and not may_be_zero):
                raise ConfigError(f'{_param(f.name)} must be positive, got {value!r}')
        if self.ball_diameter >= self.pitch_diameter:
            raise ConfigError(
                f'bearing.ball_diameter ({self.ball_diameter:g} m) must be smaller than '
                f'bearing.pitch_diameter ({self.pitch_diameter:g} m)')
        spacing = 2.0 * math.sin(math.pi / self.n_balls) * self.pitch_diameter / 2.0
        if self.ball_diameter >= spacing:
            raise ConfigError(
                f'bearing.n_balls = {self.n_balls} balls of {self.ball_diameter:g} m do not fit '
                f'on a {self.pitch_diameter:g} m pitch circle (centre spacing {spacing:g} m)')
        if self.poisson_ratio >= 0.5:
            raise ConfigError('bearing.poisson_ratio must be below 0.5, got '
                              f'{self.poisson_ratio!r}')
        if self.restitution > 1.0:
            raise ConfigError(f'bearing.restitution must be at most 1, got {self.restitution!r}')

    # ----------------------------------------------------------------- geometry
    @property
    def ball_radius(self) -> float:
        """Ball radius ``R_RE`` [m]."""
        return self.ball_diameter / 2.0

    @property
    def outer_raceway_radius(self) -> float:
        """Outer raceway radius ``R_or = (D_p + 2 R_RE + C_d/2) / 2`` (Eq. 25) [m]."""
        return (self.pitch_diameter + self.ball_diameter + self.clearance / 2.0) / 2.0

    @property
    def inner_raceway_radius(self) -> float:
        """Inner raceway radius ``(D_p - 2 R_RE - C_d/2) / 2`` [m]."""
        return (self.pitch_diameter - self.ball_diameter - self.clearance / 2.0) / 2.0

    # --------------------------------------------------------------- kinematics
    def cage_speed(self, shaft_hz: float) -> float:
        """
        Cage angular speed with the outer ring fixed.

        :param shaft_hz: shaft (inner-ring) speed [Hz].
        :returns: ``ω_c = ω_s/2 · (1 - 2R_RE/D_p)`` [rad/s].
        """
        return math.pi * shaft_hz * (1.0 - self.ball_diameter / self.pitch_diameter)

    def ball_pass_frequency_outer(self, shaft_hz: float) -> float:
        """
        Ball-pass frequency of the outer race (BPFO), zero contact angle.

        :param shaft_hz: shaft speed [Hz].
        :returns: ``N_RE ω_c / 2π`` [Hz].
        """
        return self.n_balls * self.cage_speed(shaft_hz) / (2.0 * math.pi)

    def characteristic_frequencies(self, shaft_hz: float) -> dict[str, float]:
        """
        Give the bearing's defect frequencies, outer ring fixed, zero contact angle.

        :param shaft_hz: shaft speed [Hz].
        :returns: ``{'ftf': cage, 'bpfo': ball pass outer, 'bpfi': ball pass inner,
            'bsf': ball spin}`` [Hz]. (Tables that count a ball spot striking both
            raceways, such as the Case Western one, list twice ``bsf``.)
        """
        ratio = self.ball_diameter / self.pitch_diameter
        return {'ftf': 0.5 * shaft_hz * (1.0 - ratio),
                'bpfo': 0.5 * self.n_balls * shaft_hz * (1.0 - ratio),
                'bpfi': 0.5 * self.n_balls * shaft_hz * (1.0 + ratio),
                'bsf': 0.5 * shaft_hz / ratio * (1.0 - ratio ** 2)}

    # ---------------------------------------------------------------- contacts
    @property
    def equivalent_stiffness(self) -> float:
        """Series Hertz stiffness ``k_e`` of the inner and outer contacts (Eq. 16) [N/m^n]."""
        n = self.contact_exponent
        return 1.0 / ((1.0 / self.inner_contact_stiffness) ** (1.0 / n)
                      + (1.0 / self.outer_contact_stiffness) ** (1.0 / n)) ** n

    @property
    def wave_speed(self) -> float:
        """Longitudinal wave speed ``c_0 = sqrt(E/ρ)`` (Love) [m/s]."""
        return math.sqrt(self.elastic_modulus / self.density)

    @property
    def plastic_impact_speed(self) -> float:
        """Impact speed above which an impact indents permanently, ``1e-5 c_0`` [m/s]."""
        return 1e-5 * self.wave_speed

    @property
    def azimuths(self) -> npt.NDArray[np.float64]:
        """Ball azimuths ``ψ_j = 2πj/N_RE`` from the load direction [rad]."""
        return 2.0 * np.pi * np.arange(self.n_balls) / self.n_balls

    def load_distribution(self, radial_load: float) -> LoadDistribution:
        """
        Solve the static load distribution of Eq. 15-16.

        :param radial_load: radial load carried by the balls [N], positive.
        :returns: the ring approach, per-ball deflections and loads, and the
            central ball's deflections.
        :raises ValueError: if the load is not a positive finite number.
        """
        load = float(radial_load)
        if not math.isfinite(load) or load <= 0.0:
            raise ValueError(f'radial load must be a positive number of newtons, got {load!r}')
        return _load_distribution(self, load)

    def _solve_load_distribution(self, load: float) -> LoadDistribution:
        """Solve Eq. 15-16 for a positive radial load [N] (see :meth:`load_distribution`)."""
        psi = self.azimuths
        cos_psi = np.cos(psi)
        k_e = self.equivalent_stiffness
        n = self.contact_exponent
        half_cd = self.clearance / 2.0

        def residual(ring_approach: float) -> float:
            defl = np.clip(ring_approach * cos_psi - half_cd, 0.0, None)
            return float(np.sum(k_e * defl ** n * cos_psi)) - load

        lo = half_cd
        hi = half_cd + (load / k_e) ** (1.0 / n) + 1e-12
        while residual(hi) < 0.0:
            hi = half_cd + 2.0 * (hi - half_cd)
        ring_approach = brentq(residual, lo, hi, xtol=1e-20, rtol=4.0 * np.finfo(float).eps,
                               maxiter=200)
        defl = np.clip(ring_approach * cos_psi - half_cd, 0.0, None)
        loads = k_e * defl ** n
        for arr in (psi, defl, loads):
            arr.flags.writeable = False     # the solution is cached and shared
        inner_share = (k_e / self.inner_contact_stiffness) ** (1.0 / n)
        outer_share = (k_e / self.outer_contact_stiffness) ** (1.0 / n)
        return LoadDistribution(
            radial_load=load, ring_approach=float(ring_approach), azimuths=psi,
            deflections=defl, loads=loads,
            central_inner_deflection=float(defl[0] * inner_share),
            central_outer_deflection=float(defl[0] * outer_share))

    def radial_stiffness(self, radial_load: float) -> float:
        """
        Linearised radial bearing stiffness ``K`` of Eq. 50.

        :param radial_load: radial load [N].
        :returns: ``K = n k_e Σ δ_ψj^(n-1) cos² ψ_j`` over the loaded balls [N/m].
        """
        dist = self.load_distribution(radial_load)
        loaded = dist.deflections > 0.0
        n = self.contact_exponent
        return float(n * self.equivalent_stiffness * np.sum(
            dist.deflections[loaded] ** (n - 1.0) * np.cos(dist.azimuths[loaded]) ** 2))

    def contact_damping(self, radial_load: float) -> float:
        """
        Damping coefficient of one ball contact, Eq. 49-53.

        :param radial_load: radial load [N].
        :returns: ``c = factor · K / (2 Σ cos² ψ_j)`` over the loaded balls [N s/m].
        """
        dist = self.load_distribution(radial_load)
        loaded = dist.deflections > 0.0
        cos2 = float(np.sum(np.cos(dist.azimuths[loaded]) ** 2))
        return self.damping_factor * self.radial_stiffness(radial_load) / (2.0 * cos2)

    @property
    def inner_ring_weight(self) -> float:
        """Weight of the mass attached to the inner ring, ``m_i g`` [N]."""
        return self.inner_mass * self.gravity


@lru_cache(maxsize=64)
def _load_distribution(bearing: Bearing, load: float) -> LoadDistribution:
    """
    Solve the load distribution once per bearing and load (cached).

    The simulator sets its operating point at every change of a drifting speed and the
    estimator tabulates every speed node, each asking for the same load's distribution
    (a simulated 3% drift spent half its time solving it again).
    """
    return bearing._solve_load_distribution(load)
