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
Parameter schema shared by the YAML loader, the command line and the nodes.

Every physical parameter of the package is described once here: its
parameter name (as in ``config/table1.yaml`` and on the ROS parameter
server), its Python type, unit, allowed range and a description that states
the unit. The nodes build their ``ParameterDescriptor`` objects from these
specs, the YAML loader validates against them, so a key, a unit or a range
can never disagree between the three.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Union

Number = Union[int, float]


class FloatArray(list):
    """Kind of a parameter that is a list of doubles (a ROS double array)."""


@dataclass(frozen=True)
class ParamSpec:
    """
    Description of one parameter.

    :param name: dotted parameter name, for example ``bearing.ball_mass``.
    :param kind: ``float``, ``int``, ``str`` or ``bool``.
    :param description: one sentence that states the unit in brackets.
    :param minimum: smallest allowed value (numbers only), inclusive.
    :param maximum: largest allowed value (numbers only), inclusive.
    :param choices: allowed values (strings only).
    :param read_only: whether a change needs a restart of the node.
    """

    name: str
    kind: type
    description: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False
    exclusive_minimum: bool = False

    def range_text(self) -> str:
        """
        Describe the allowed values in words.

        :returns: for example ``'in (0, 1e3]'`` or ``'one of polar, cartesian'``.
        """
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        if self.kind is FloatArray:
            lo = '(' if self.exclusive_minimum else '['
            lo_v = '-inf' if self.minimum is None else f'{self.minimum:g}'
            hi_v = 'inf' if self.maximum is None else f'{self.maximum:g}'
            return f'a list of doubles, each in {lo}{lo_v}, {hi_v}]'
        if self.kind in (int, float):
            lo = '(' if self.exclusive_minimum else '['
            lo_v = '-inf' if self.minimum is None else f'{self.minimum:g}'
            hi_v = 'inf' if self.maximum is None else f'{self.maximum:g}'
            return f'in {lo}{lo_v}, {hi_v}]'
        return f'a {self.kind.__name__}'

    def check(self, value: object) -> str | None:
        """
        Check one value against this spec.

        :param value: the candidate value, as parsed from YAML or the command line.
        :returns: ``None`` if the value is allowed, else a one-line reason that names
            the key and the allowed range.
        """
        kind_name = {float: 'a double', int: 'an integer', str: 'a string',
                     bool: 'a bool', list: 'a list', FloatArray: 'a list of doubles'}[self.kind]
        if self.kind is FloatArray:
            if not isinstance(value, (list, tuple)):
                return (f"parameter '{self.name}' must be a list of doubles, "
                        f'got {type(value).__name__} {value!r}')
            element = ParamSpec(f'{self.name}[]', float, self.description, self.minimum,
                                self.maximum, exclusive_minimum=self.exclusive_minimum)
            for item in value:
                problem = element.check(item)
                if problem is not None:
                    return problem
            return None
        if self.kind is float:
            ok_type = isinstance(value, float) and not isinstance(value, bool)
        elif self.kind is int:
            ok_type = isinstance(value, int) and not isinstance(value, bool)
        else:
            ok_type = isinstance(value, self.kind)
        if not ok_type:
            hint = ''
            if self.kind is float and isinstance(value, int) and not isinstance(value, bool):
                hint = f' (write it with a decimal point: {value}.0)'
            return (f"parameter '{self.name}' must be {kind_name}, "
                    f'got {type(value).__name__} {value!r}{hint}')
        if self.kind in (int, float):
            v = float(value)  # type: ignore[arg-type]
            if not math.isfinite(v):
                return f"parameter '{self.name}' must be finite, got {value!r}"
            too_low = self.minimum is not None and (
                v <= self.minimum if self.exclusive_minimum else v < self.minimum)
            too_high = self.maximum is not None and v > self.maximum
            if too_low or too_high:
                return (f"parameter '{self.name}' = {value!r} is out of range: "
                        f'it must be {self.range_text()}')
        if self.choices and value not in self.choices:
            return (f"parameter '{self.name}' = {value!r} is not allowed: "
                    f'it must be {self.range_text()}')
        return None


def _pos(name: str, description: str, maximum: float | None = None,
         read_only: bool = True) -> ParamSpec:
    return ParamSpec(name, float, description, minimum=0.0, maximum=maximum,
                     exclusive_minimum=True, read_only=read_only)


#: The ``bearing.*`` block: every Table 1 value of the paper plus the values it leaves open.
BEARING_PARAMS: tuple[ParamSpec, ...] = (
    _pos('bearing.pitch_diameter', 'Pitch diameter D_p [m].', 10.0),
    _pos('bearing.ball_diameter', 'Rolling-element (ball) diameter 2 R_RE [m].', 1.0),
    ParamSpec('bearing.inner_curvature', float,
              'Normalised inner-raceway groove curvature f_i (groove radius over ball '
              'diameter) [1].', minimum=0.5, maximum=1.0, read_only=True),
    ParamSpec('bearing.outer_curvature', float,
              'Normalised outer-raceway groove curvature f_o (groove radius over ball '
              'diameter) [1].', minimum=0.5, maximum=1.0, read_only=True),
    ParamSpec('bearing.contact_exponent', float,
              'Hertz load-deflection exponent n (1.5 for point contact) [1].',
              minimum=1.0, maximum=2.0, read_only=True),
    ParamSpec('bearing.friction_coefficient', float,
              'Ball-raceway friction coefficient [1] (recorded; the radial-plane model '
              'does not use it).', minimum=0.0, maximum=1.0, read_only=True),
    ParamSpec('bearing.clearance', float, 'Diametral clearance C_d [m].',
              minimum=0.0, maximum=1e-3, read_only=True),
    ParamSpec('bearing.n_balls', int, 'Number of rolling elements N_RE [1].',
              minimum=3, maximum=100, read_only=True),
    _pos('bearing.elastic_modulus', "Young's modulus of balls and rings E [Pa].", 1e13),
    _pos('bearing.ball_mass', 'Mass of one ball m_RE [kg]; when left out, rho pi D^3 / 6 '
         'from bearing.ball_diameter and bearing.density.', 100.0),
    _pos('bearing.inner_mass', 'Mass attached to the inner ring m_i [kg].', 1e5),
    _pos('bearing.outer_mass', 'Mass attached to the outer ring m_o [kg].', 1e5),
    _pos('bearing.pedestal_stiffness', 'Radial stiffness of the pedestal k_o [N/m].', 1e12),
    ParamSpec('bearing.pedestal_damping', float, 'Radial damping of the pedestal c_o [N s/m].',
              minimum=0.0, maximum=1e9, read_only=True),
    ParamSpec('bearing.gravity', float,
              'Gravitational acceleration along the radial load direction g [m/s^2].',
              minimum=0.0, maximum=100.0, read_only=True),
    _pos('bearing.inner_contact_stiffness',
         'Ball-inner raceway Hertz stiffness k_RE-i [N/m^1.5]; when left out, derived from '
         'the geometry by Hertz point-contact theory (Hamrock-Brewe closed forms).', 1e14),
    _pos('bearing.outer_contact_stiffness',
         'Ball-outer raceway Hertz stiffness k_RE-o [N/m^1.5]; when left out, derived from '
         'the geometry by Hertz point-contact theory (Hamrock-Brewe closed forms).', 1e14),
    _pos('bearing.density', 'Density of the ball and ring steel rho [kg/m^3].', 1e5),
    ParamSpec('bearing.restitution', float,
              'Coefficient of restitution e of a ball-edge impact [1].',
              minimum=0.0, maximum=1.0, exclusive_minimum=True, read_only=True),
    ParamSpec('bearing.damping_factor', float,
              'Bearing damping factor of Eq. 49, c_B = factor * K [s] (paper: 0.25e-5 to '
              '2.5e-5 s).', minimum=0.0, maximum=1e-2, read_only=True),
    ParamSpec('bearing.poisson_ratio', float, "Poisson's ratio of the ball and ring steel "
              'nu [1], for the contact stiffnesses derived from the geometry.',
              minimum=0.0, maximum=0.49, read_only=True),
    _pos('spall.depth', 'Depth of the spall floor below the outer raceway d [m].', 0.1),
    _pos('spall.edge_radius', 'Radius of the rounded spall edges [m].', 1e-2),
)

#: bearing parameters a file may leave out: derived from the others (see
#: :func:`spall_estimator.config.derive_bearing_values`) or, for Poisson's ratio, 0.3
DERIVED_BEARING_PARAMS: tuple[str, ...] = (
    'bearing.inner_contact_stiffness', 'bearing.outer_contact_stiffness', 'bearing.ball_mass')
OPTIONAL_BEARING_DEFAULTS: dict[str, float] = {'bearing.poisson_ratio': 0.3}

#: Operating point shared by the command line and both nodes.
OPERATING_PARAMS: tuple[ParamSpec, ...] = (
    _pos('shaft_speed', 'Inner-ring (shaft) rotation speed [Hz, rev/s].', 1000.0,
         read_only=False),
    _pos('radial_load', 'Total static radial load carried by the balls, including the '
         "inner ring's weight [N].", 1e7, read_only=False),
)

#: the simulator node's own parameters (beyond the bearing block and the operating point)
SIMULATOR_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('sample_rate', float, 'Output sample rate [Hz].', minimum=1000.0,
              maximum=1e6, read_only=True),
    ParamSpec('frame_size', int, 'Samples per published frame [1].', minimum=1,
              maximum=1_000_000, read_only=True),
    ParamSpec('spall.width', float, 'Simulated spall width, the distance between the '
              "edges' centres; 0 for a healthy bearing [m].", minimum=0.0, maximum=0.02),
    ParamSpec('spall.growth_rate', float, 'Growth of the simulated spall width from '
              'spall.width on [m/s]; 0 for a spall that does not grow.', minimum=0.0,
              maximum=1e-3),
    ParamSpec('model', str, 'Simulation model: general (multi-body, Sect. 3) or reduced '
              '(Sect. 2.3).', choices=('general', 'reduced'), read_only=True),
    ParamSpec('noise.std', float, 'White sensor noise standard deviation [m/s^2].',
              minimum=0.0, maximum=1e4),
    ParamSpec('sensor.modes.frequencies', FloatArray, 'Natural frequencies of the '
              'structural modes (housing, mount) between ring and sensor, in cascade [Hz]; '
              '0 for none ([0.0]: a flat sensor).', minimum=0.0, maximum=1e6,
              read_only=True),
    ParamSpec('sensor.modes.dampings', FloatArray, 'Damping ratios of the modes [1]: one '
              'per mode, or one for all.', minimum=0.0, maximum=1.0, exclusive_minimum=True,
              read_only=True),
    ParamSpec('sensor.modes.gains', FloatArray, 'Participation of each mode [1]: the '
              'share of the signal that passes through it; one per mode, or one for all.',
              minimum=0.0, maximum=1.0, exclusive_minimum=True, read_only=True),
    ParamSpec('sensor.modes.warm_shift', float, "Relative change of every mode's frequency "
              'as the machine warms (a mount that softens: negative) [1]; 0 for modes that '
              'stay put.', minimum=-0.5, maximum=0.5, read_only=True),
    ParamSpec('sensor.modes.warm_seconds', float, 'Thermal time constant with which the '
              'modes approach their warm frequencies [s].', minimum=0.0, maximum=36000.0,
              exclusive_minimum=True, read_only=True),
    ParamSpec('sensor.shaft_harmonics', FloatArray, "Amplitudes of the shaft speed's 1st, "
              '2nd, ... harmonic [m/s^2]; [0.0] for none.', minimum=0.0, maximum=1e4,
              read_only=True),
    ParamSpec('sensor.gear.teeth', int, 'Teeth of a gear on the shaft (mesh frequency = '
              'teeth x shaft speed) [1]; 0 for none.', minimum=0, maximum=10000,
              read_only=True),
    ParamSpec('sensor.gear.harmonics', FloatArray, "Amplitudes of the gear mesh's 1st, "
              '2nd, ... harmonic [m/s^2]; [0.0] for none.', minimum=0.0, maximum=1e4,
              read_only=True),
    ParamSpec('sensor.pwm.carrier', float, "A motor drive's PWM carrier frequency [Hz]; 0 for "
              'none.', minimum=0.0, maximum=1e6, read_only=True),
    ParamSpec('sensor.pwm.amplitudes', FloatArray, 'Amplitudes of the PWM carrier, then of '
              'each pair of its sidebands at +-2, +-4, ... times the electrical frequency '
              '[m/s^2]; [0.0] for none.', minimum=0.0, maximum=1e4, read_only=True),
    ParamSpec('sensor.pwm.pole_pairs', int, "The motor's pole pairs: its electrical frequency "
              'is pole pairs x shaft speed [1].', minimum=1, maximum=100, read_only=True),
    ParamSpec('sensor.slip', float, "Standard deviation of the cage's random speed factor, "
              'drawn anew each ball-pass period: the passages are spaced randomly by this '
              'fraction of the period [1].', minimum=0.0, maximum=0.2, read_only=True),
    ParamSpec('sensor.speed_drift', float, 'Relative standard deviation of a slow random '
              'drift of the shaft speed, which joint_states follows [1].', minimum=0.0,
              maximum=0.2, read_only=True),
    ParamSpec('sensor.drift_seconds', float, 'Correlation time of the speed drift [s].',
              minimum=0.0, maximum=3600.0, exclusive_minimum=True, read_only=True),
    ParamSpec('seed', int, 'Seed of the noise generator [1].', minimum=0,
              maximum=2 ** 31 - 1, read_only=True),
    ParamSpec('realtime', bool, 'Pace frames to the clock (true) or publish as fast as '
              'possible (false).', read_only=True),
    ParamSpec('hardware_id', str, 'Identifier of the simulated bearing.', read_only=True),
)

#: the estimator node's own parameters
ESTIMATOR_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('sample_rate', float, 'Expected sample rate of the frames [Hz]; frames at '
              'another rate are dropped and reported.', minimum=1000.0, maximum=1e6,
              read_only=True),
    ParamSpec('speed.source', str, "Where the shaft speed comes from: 'joint_states' or "
              "'parameter' (shaft_speed).", choices=('joint_states', 'parameter')),
    ParamSpec('speed.joint_name', str, 'Joint of joint_states whose velocity is the shaft '
              'speed [name].'),
    ParamSpec('method', str, 'Width expression for the time-to-impact.',
              choices=('polar-exact', 'polar', 'cartesian', 'cartesian-approx', 'reference',
                       'arc')),
    ParamSpec('window.passes', int, 'Passages in the sliding window [1].', minimum=1,
              maximum=100_000, read_only=True),
    ParamSpec('window.seconds', float, 'Also drop passages older than this, counted back '
              'from the newest [s]; 0 for no time limit.', minimum=0.0, maximum=86400.0,
              read_only=True),
    ParamSpec('health.warn_width', float, 'Spall width from which the estimate is a WARN '
              '[m]; below health.error_width.', minimum=0.0, maximum=0.1),
    ParamSpec('health.error_width', float, 'Spall width from which the estimate is an '
              'ERROR [m]; above health.warn_width.', minimum=0.0, maximum=0.1),
    ParamSpec('detector.impact_sharpness', float, 'Least sharpness of an impact [1]: the '
              'ratio of its spike through a narrow (1.5 samples) and a wide (2.45 samples) '
              'filter. 0.7 suits a sensor flat to 10 kHz or more; for one resonating at 6-8 '
              'kHz (a magnet mount) 0.55 keeps the impacts of spalls near the lower bound, '
              'at the cost of recognising fewer spalls below it.', minimum=0.0, maximum=1.0,
              read_only=True),
    ParamSpec('detector.equalise', bool, "Undo the measurement chain's resonances (a "
              'housing or mount ringing at 2-20 kHz) by the blind modal equaliser before '
              'timing A and D (a flat sensor passes unchanged).', read_only=True),
    ParamSpec('detector.ensemble', bool, 'Where single passages drown in noise (fewer than '
              'half of the ball passes resolved), follow the impacts from period to period, '
              'align the passages on them and time A and D on their average (up to 1000 '
              'passages; window.seconds applies).', read_only=True),
    ParamSpec('history.path', str, 'SQLite file that keeps every estimate update, so the '
              'trend goes on across restarts [path]; empty for none. A damaged or foreign '
              'file is set aside (renamed) and a new one started.', read_only=True),
    ParamSpec('trend.seconds', float, 'Stream time of history the growth rate is fitted '
              'over, back from the newest estimate [s].', minimum=1.0, maximum=3.2e8),
    ParamSpec('output.min_period', float, 'Least stream time between two evaluations of '
              'the windowed estimate, and so between two spall/width messages [s]; 0 for '
              'every update (the estimate costs more than the detection). The node detects '
              'on blocks of 0.25 s of stream, so it evaluates at most once a block.',
              minimum=0.0, maximum=3600.0),
    ParamSpec('hardware_id', str, 'Identifier of the monitored bearing.', read_only=True),
    ParamSpec('qos.reliability', str, "Reliability of the accel subscription: 'reliable' "
              "or 'best_effort'.", choices=('reliable', 'best_effort'), read_only=True),
)

SIMULATOR_DEFAULTS = {'sample_rate': 51200.0, 'frame_size': 1024, 'spall.width': 0.002,
                      'spall.growth_rate': 0.0,
                      'model': 'general', 'noise.std': 0.0, 'seed': 0, 'realtime': True,
                      # (no empty lists: rclpy cannot type them, and a parameter left
                      # without a value breaks ros2 param dump)
                      'sensor.modes.frequencies': [0.0], 'sensor.modes.dampings': [0.05],
                      'sensor.modes.gains': [1.0], 'sensor.modes.warm_shift': 0.0,
                      'sensor.modes.warm_seconds': 60.0, 'sensor.shaft_harmonics': [0.0],
                      'sensor.gear.teeth': 0, 'sensor.gear.harmonics': [0.0],
                      'sensor.pwm.carrier': 0.0, 'sensor.pwm.amplitudes': [0.0],
                      'sensor.pwm.pole_pairs': 2,
                      'sensor.slip': 0.0,
                      'sensor.speed_drift': 0.0, 'sensor.drift_seconds': 2.0,
                      'hardware_id': 'simulated_bearing'}
ESTIMATOR_DEFAULTS = {'sample_rate': 51200.0, 'speed.source': 'joint_states',
                      'speed.joint_name': 'shaft', 'method': 'polar-exact',
                      'window.passes': 100, 'window.seconds': 0.0,
                      'health.warn_width': 0.001,
                      'health.error_width': 0.003, 'detector.impact_sharpness': 0.7,
                      'detector.equalise': True, 'detector.ensemble': True,
                      'output.min_period': 0.1, 'hardware_id': 'bearing',
                      'history.path': '', 'trend.seconds': 86400.0,
                      'qos.reliability': 'reliable'}

#: the process-level list of bearings (nodes/common.py: one node per name)
BEARINGS_SPEC = ParamSpec(
    'bearings', list, 'Names of the bearings this process serves: one node per name, each in '
    'its own namespace (/<name>/accel, /<name>/spall/width, ...), with its own parameters '
    "(a file section '/<name>/<node>'; '/**' shared) and hardware_id; unset for one node "
    'as started.', read_only=True)

#: the process-level executor (nodes/common.py)
EXECUTOR_SPEC = ParamSpec(
    'executor', str, "Executor of the process's nodes: 'events' (rclpy's EventsExecutor, in "
    "C++: about half the CPU per message) or 'single_threaded' (rclpy's Python one).",
    choices=('events', 'single_threaded'), read_only=True)

#: parameters every rclpy node declares by itself (a file written by ros2 param dump has them)
ROS_NODE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('use_sim_time', bool, 'Take the time from /clock (rclpy).'),
    ParamSpec('start_type_description_service', bool, 'Offer the type description service '
              '(rclpy).', read_only=True),
)
