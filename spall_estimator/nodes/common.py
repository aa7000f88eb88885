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

"""Helpers shared by the nodes: parameters from specs, frame messages, the run loop."""

from __future__ import annotations

import importlib
import signal
import sys
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from spall_estimator.errors import SpallEstimatorError
from spall_estimator.parameters import FloatArray, ParamSpec
from spall_estimator.transport import frames as ff
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

_TYPE = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
         str: ParameterType.PARAMETER_STRING, bool: ParameterType.PARAMETER_BOOL,
         list: ParameterType.PARAMETER_STRING_ARRAY,
         FloatArray: ParameterType.PARAMETER_DOUBLE_ARRAY}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """
    Build the ``ParameterDescriptor`` of a spec: type, description with units, range.

    :param spec: the parameter's spec.
    :returns: the descriptor.
    """
    desc = ParameterDescriptor(
        name=spec.name, type=_TYPE[spec.kind], read_only=spec.read_only,
        description=spec.description,
        additional_constraints=f'Allowed: {spec.range_text()}')
    if spec.kind is float and (spec.minimum is not None or spec.maximum is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum if spec.minimum is not None else -1e300),
            to_value=float(spec.maximum if spec.maximum is not None else 1e300), step=0.0)]
    if spec.kind is int and (spec.minimum is not None or spec.maximum is not None):
        desc.integer_range = [IntegerRange(
            from_value=int(spec.minimum if spec.minimum is not None else -2 ** 62),
            to_value=int(spec.maximum if spec.maximum is not None else 2 ** 62), step=1)]
    return desc


def declare(node: Node, specs: Iterable[ParamSpec], defaults: dict[str, Any]) -> dict[str, Any]:
    """
    Declare parameters from specs and return their values.

    A value of the wrong type is refused by rclpy itself (the descriptors carry the
    types); a value out of range or not among the choices raises ``ValueError`` with
    the key and the allowed values.

    :param node: the node.
    :param specs: the parameters to declare.
    :param defaults: default value of every spec, by name.
    :returns: ``{name: value}``.
    """
    values = {}
    for spec in specs:
        param = node.declare_parameter(spec.name, defaults[spec.name], descriptor(spec))
        value = param.value
        if spec.kind in (list, FloatArray):
            value = list(value)
        problem = spec.check(value)
        if problem is not None:
            raise ValueError(problem)
        values[spec.name] = value
    return values


def frame_message(samples: np.ndarray, stamp_sec: int, stamp_nanosec: int,
                  sample_rate: float, seq: int) -> Float64MultiArray:
    """
    Build a ``Float64MultiArray`` frame (the project's frame format).

    :param samples: acceleration [m/s^2].
    :param stamp_sec: [s] of the first sample.
    :param stamp_nanosec: [ns] of the first sample.
    :param sample_rate: [Hz].
    :param seq: frame counter.
    :returns: the message.
    """
    msg = Float64MultiArray()
    n = int(np.asarray(samples).size)
    msg.layout.dim = [MultiArrayDimension(label=d['label'], size=d['size'], stride=d['stride'])
                      for d in ff.layout_dims(n)]
    msg.layout.data_offset = ff.DATA_OFFSET
    msg.data = ff.encode_payload(samples, stamp_sec, stamp_nanosec, sample_rate, seq)
    return msg


def decode_message(msg: Float64MultiArray) -> ff.AccelFrame:
    """
    Decode a frame message without copying its samples.

    :param msg: the message.
    :returns: the frame.
    :raises FrameError: if it does not follow the frame format.
    """
    data = np.frombuffer(msg.data, dtype=np.float64) if len(msg.data) else np.zeros(0)
    return ff.decode(msg.layout.dim, msg.layout.data_offset, data)


def message_class(type_name: str) -> Any:
    """
    Import the rclpy message class of a type name such as ``std_msgs/msg/Float64``.

    :param type_name: ``package/msg/Name``.
    :returns: the class.
    :raises ValueError: if it is not installed.
    """
    try:
        pkg, kind, name = type_name.split('/')
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ValueError, ImportError, AttributeError) as err:
        raise ValueError(f'message type {type_name} is not available here') from err


def spin_node(factory: Callable[[], Node], args: Sequence[str] | None = None,
              until: Callable[[Node], bool] | None = None, name: str = 'node') -> int:
    """
    Create a node, spin it until shutdown, and tear it down the Jazzy way.

    SIGINT and SIGTERM end the node cleanly with exit code 0. A node that fails to
    start (a refused parameter file, say) prints one line and exits with code 2.

    :param factory: builds the node (after ``rclpy.init``).
    :param args: command line arguments, ROS arguments included.
    :param until: optional predicate checked after each spin; true ends the node.
    :param name: the node's name, for messages before it exists.
    :returns: the exit code.
    """
    # SIGINT and SIGTERM only raise a flag, and the loop below ends at its next turn (at
    # most 0.1 s): rclpy's own SIGINT handler raises KeyboardInterrupt wherever the
    # interpreter is, which under load left the node's handle marked in use, so that
    # destroy_node() waited for ever (6 of 12 Ctrl-C's with both cores busy), and a
    # Python handler calling rclpy can deadlock on the context's lock if the signal
    # lands inside rclpy.ok()
    stop: list[int] = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    node = None
    try:
        node = factory()
        while rclpy.ok() and not stop:
            rclpy.spin_once(node, timeout_sec=0.1)
            if until is not None and until(node):
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as err:  # noqa: B902 - sorted below: a stop, a refusal, or a bug
        if stop or not rclpy.ok():
            # raised while stopping (the signal came while the node was being built, or
            # rclpy's executor met the context already shut down): a clean stop
            _teardown(node)
            return 0
        if not isinstance(err, (ValueError, RuntimeError, ParameterException,
                                NameValidationException, SpallEstimatorError)):
            raise
        who = node.get_name() if node is not None else name
        print(f'{who}: error: {err}', file=sys.stderr)
        _teardown(node)
        return 2
    _teardown(node)
    return 0


def _teardown(node: Node | None) -> None:
    """Destroy the node (if it was built) and shut rclpy down, the Jazzy way."""
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()


def declare_bearing_node(node: Node, own: Sequence[ParamSpec], defaults: dict[str, Any]
                         ) -> dict[str, Any]:
    """
    Declare the shared bearing and operating-point parameters, then the node's own.

    Defaults of the shared block come from ``config/table1.yaml`` (the single source of
    the default bearing). A parameter file key that no node of the package knows is
    refused, naming it.

    :param node: the node.
    :param own: the node's own specs.
    :param defaults: their defaults.
    :returns: every value by name.
    :raises ValueError: for an unknown key or a value out of range.
    """
    from spall_estimator.config import derive_bearing_values, load_config
    from spall_estimator.config import OPTIONAL_BEARING_PARAMS, REQUIRED_BEARING_PARAMS
    from spall_estimator.parameters import BEARING_PARAMS, DERIVED_BEARING_PARAMS
    from spall_estimator.parameters import ESTIMATOR_PARAMS, OPERATING_PARAMS
    from spall_estimator.parameters import SIMULATOR_PARAMS
    table = dict(load_config().parameters)
    # parameters rclpy declares by itself (use_sim_time, start_type_description_service)
    own_by_rclpy = set(node._parameters)
    overrides = getattr(node, '_parameter_overrides', {}) or {}
    given = [spec.name for spec in BEARING_PARAMS if spec.name in overrides]
    if given:
        # a file that describes a bearing must describe all of it: a forgotten key must
        # not quietly become a Table 1 value of another bearing (only the stiffnesses and
        # the ball mass, derived from the geometry, and Poisson's ratio may be left out)
        missing = [spec for spec in REQUIRED_BEARING_PARAMS if spec.name not in overrides]
        if missing:
            spec = missing[0]
            raise ValueError('the parameters describe the bearing but miss '
                             f"'{spec.name}' ({spec.description} Allowed: "
                             f'{spec.range_text()})')
    derived = [s for s in OPTIONAL_BEARING_PARAMS if s.name in DERIVED_BEARING_PARAMS]
    first = [s for s in BEARING_PARAMS if s not in derived] + list(OPERATING_PARAMS)
    values = declare(node, first, table)
    if given:
        # the defaults of the derived values follow the given geometry, not Table 1
        geometry = {s.name: values[s.name] for s in first if s in BEARING_PARAMS}
        geometry.update({s.name: overrides[s.name].value for s in derived
                         if s.name in overrides})
        bearing_defaults, _ = derive_bearing_values(geometry)
    else:
        bearing_defaults = table
    values.update(declare(node, derived, bearing_defaults))
    values.update(declare(node, own, defaults))
    known = {s.name for s in BEARING_PARAMS + OPERATING_PARAMS + SIMULATOR_PARAMS
             + ESTIMATOR_PARAMS} | own_by_rclpy
    for name in overrides:
        if name not in known and not name.startswith('qos_overrides.'):
            raise ValueError(f"unknown parameter '{name}' (from a parameter file or -p; "
                             f"known: {', '.join(sorted(known))})")
    return values


def check_update(specs: Sequence[ParamSpec], params: Sequence[Any]) -> str | None:
    """
    Check a set-parameters request against the specs.

    :param specs: the node's specs.
    :param params: the ``rclpy.parameter.Parameter`` objects of the request.
    :returns: None if every value is allowed, else the reason.
    """
    by_name = {s.name: s for s in specs}
    for p in params:
        spec = by_name.get(p.name)
        if spec is None:
            continue
        value = list(p.value) if spec.kind in (list, FloatArray) else p.value
        problem = spec.check(value)
        if problem is not None:
            return problem
    return None
