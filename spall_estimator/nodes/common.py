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

from dataclasses import dataclass
import faulthandler
import importlib
import re
import signal
import sys
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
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


#: a bearing's name: one ROS name token (it becomes a namespace)
_TOKEN = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
#: the longest a process's teardown may take before it is ended (see _teardown; ros2
#: launch, 5 s after its SIGINT, sends SIGTERM, and SIGKILL 5 s later) [s]
TEARDOWN_LIMIT_S = 5.0


@dataclass(frozen=True)
class Placement:
    """
    Where one node of a process lives, and the arguments that apply to it.

    :param bearing: the bearing's name (its namespace under the process's own), or
        ``None`` for the one node of a process started without ``bearings``.
    :param node_name: the node's name (after a ``__node`` remapping).
    :param namespace: namespace to create the node in, or ``None`` for the arguments'.
    :param cli_args: the node's own ROS arguments (``None``: the process's, global).
    :param params_files: every ``--params-file`` that applies to the node, in order.
    """

    bearing: str | None
    node_name: str
    namespace: str | None = None
    cli_args: list[str] | None = None
    params_files: tuple[str, ...] = ()

    @classmethod
    def as_started(cls, node_name: str) -> Placement:
        """
        Place the one node of a process started without ``bearings``.

        :param node_name: the node's name.
        :returns: the placement, with the command line's parameter files.
        """
        return cls(None, node_name, params_files=params_files_of(ros_arguments(sys.argv)))

    def defaults(self, base: dict[str, Any]) -> dict[str, Any]:
        """
        Give a node's parameter defaults, ``hardware_id`` the bearing's name under ``bearings``.

        :param base: the node's own defaults.
        :returns: a copy, adjusted.
        """
        out = dict(base)
        if self.bearing is not None:
            out['hardware_id'] = self.bearing
        return out

    def node_kwargs(self) -> dict[str, Any]:
        """Give the keyword arguments of ``Node.__init__`` that place the node."""
        if self.bearing is None:
            return {}
        return {'namespace': self.namespace, 'cli_args': self.cli_args,
                'use_global_arguments': False}


def ros_arguments(argv: Sequence[str]) -> list[str]:
    """
    Collect the ROS arguments of a command line.

    :param argv: the command line (``sys.argv`` or a node's ``args``).
    :returns: every token inside ``--ros-args ... [--]`` blocks, in order.
    """
    out: list[str] = []
    inside = False
    for token in argv:
        if token == '--ros-args':
            inside = True
        elif token == '--' and inside:
            inside = False
        elif inside:
            out.append(token)
    return out


def params_files_of(ros_args: Sequence[str]) -> tuple[str, ...]:
    """
    Give the ``--params-file`` paths among ROS arguments.

    :param ros_args: tokens from :func:`ros_arguments`.
    :returns: the paths, in order.
    """
    return tuple(ros_args[i + 1] for i, t in enumerate(ros_args[:-1])
                 if t == '--params-file')


def _unplaced(ros_args: Sequence[str]) -> list[str]:
    """ROS arguments without the remappings of the node's name and namespace."""
    out: list[str] = []
    skip = False
    for i, token in enumerate(ros_args):
        if skip:
            skip = False
            continue
        if token in ('-r', '--remap') and i + 1 < len(ros_args):
            rule = ros_args[i + 1].split(':=')[0]
            if rule.split(':')[-1] in ('__ns', '__node', '__name'):
                skip = True
                continue
        out.append(token)
    return out


def placements(name: str, argv: Sequence[str] | None) -> tuple[list[Placement], str]:
    """
    Read the ``bearings`` and ``executor`` parameters and place one node per bearing.

    Without ``bearings`` the process runs one node as started. With it, each bearing
    gets its node, named as the process's node, in the namespace
    ``<process namespace>/<bearing>``, with the process's parameter files and
    ``-p`` values (so a file section ``/<bearing>/<node>`` applies to it alone).

    :param name: the node's name.
    :param argv: the command line (``None``: ``sys.argv``).
    :returns: the placements and the executor's kind.
    :raises ValueError: for a malformed ``bearings`` list, naming it.
    """
    from rclpy.parameter import Parameter
    from spall_estimator.parameters import BEARINGS_SPEC, EXECUTOR_SPEC

    ros_args = ros_arguments(sys.argv if argv is None else argv)
    probe = Node(name, start_parameter_services=False, enable_rosout=False)
    try:
        value = probe.declare_parameter('bearings', Parameter.Type.STRING_ARRAY,
                                        descriptor(BEARINGS_SPEC)).value
        kind = probe.declare_parameter('executor', 'events', descriptor(EXECUTOR_SPEC)).value
        problem = EXECUTOR_SPEC.check(kind)
        if problem is not None:
            raise ValueError(problem)
        base = probe.get_namespace().rstrip('/')
        node_name = probe.get_name()
    finally:
        probe.destroy_node()
    files = params_files_of(ros_args)
    names = [str(v) for v in (value or [])]
    if not names or names == ['']:
        return [Placement(None, node_name, params_files=files)], kind
    for bearing in names:
        if not _TOKEN.match(bearing):
            raise ValueError(f'bearings: {bearing!r} is not a valid name (a letter, then '
                             'letters, digits or underscores): it becomes a namespace')
    if len(set(names)) != len(names):
        raise ValueError(f'bearings: names repeat in {names}')
    cli = ['--ros-args', *_unplaced(ros_args)]
    return [Placement(b, node_name, f'{base}/{b}', cli, files) for b in names], kind


def spin_node(factory: Callable[..., Node], args: Sequence[str] | None = None,
              until: Callable[[Node], bool] | None = None, name: str = 'node',
              bearings: bool = False) -> int:
    """
    Create the node (or one per bearing), spin until shutdown, tear down the Jazzy way.

    SIGINT and SIGTERM end every node cleanly with exit code 0. A node that fails to
    start (a refused parameter file, say) prints one line and exits with code 2.

    :param factory: builds a node (after ``rclpy.init``); with ``bearings``, from a
        :class:`Placement`.
    :param args: command line arguments, ROS arguments included.
    :param until: optional predicate checked after each spin; true ends the node.
    :param name: the node's name, for messages before it exists.
    :param bearings: serve the ``bearings`` parameter: one node per bearing, one executor.
    :returns: the exit code.
    """
    # SIGINT and SIGTERM only raise a flag, and the loop below ends at its next turn (at
    # most 0.1 s): rclpy's own SIGINT handler raises KeyboardInterrupt wherever the
    # interpreter is, which under load left the node's handle marked in use, so that
    # destroy_node() waited for ever (6 of 12 Ctrl-C's with both cores busy), and a
    # Python handler calling rclpy can deadlock on the context's lock if the signal
    # lands inside rclpy.ok()
    # (raising from the handler while the nodes are built ended starts sooner, but hung
    # one stop in 300 under load, as above: the flag is checked between nodes instead)
    from spall_estimator.nodes import STOP_REQUESTED
    stop: list[int] = list(STOP_REQUESTED)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    if stop:
        return 0   # asked to stop while importing
    nodes: list[Node] = []
    who = name
    executor = None
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        if bearings:
            places, kind = placements(name, args)
            executor = make_executor(kind)
            for place in places:
                if stop:
                    break
                who = place.namespace.lstrip('/') + '/' + name if place.bearing else name
                nodes.append(factory(place))
                executor.add_node(nodes[-1])
        else:
            executor = make_executor('single_threaded')
            nodes.append(factory())
            executor.add_node(nodes[-1])
        who = name
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
            if until is not None and until(nodes[0]):
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as err:  # noqa: B902 - sorted below: a stop, a refusal, or a bug
        if stop or not rclpy.ok():
            # raised while stopping (the signal came while the node was being built, or
            # rclpy's executor met the context already shut down): a clean stop
            _teardown(executor, nodes)
            return 0
        if not isinstance(err, (ValueError, RuntimeError, ParameterException,
                                NameValidationException, SpallEstimatorError)):
            raise
        print(f'{who}: error: {err}', file=sys.stderr)
        _teardown(executor, nodes)
        return 2
    _teardown(executor, nodes)
    return 0


def _teardown(executor: Any, nodes: Sequence[Node]) -> None:
    """
    Shut the executor down, destroy the nodes that were built, shut rclpy down.

    The executor goes first, as in ros2/examples: it lets go of every node's entities
    while they still exist (the EventsExecutor frees their callbacks only when it next
    updates them; with the nodes destroyed first, one of some forty stops of a noisy
    node whose source stopped with it busy-looped in that update for ever, SIGINT and
    SIGTERM unheard). Should anything in rclpy or the middleware still hang, the process ends
    after :data:`TEARDOWN_LIMIT_S` with every thread's stack on stderr and exit code 1
    (``faulthandler``'s watchdog: a C thread, it needs no GIL).
    """
    faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S, exit=True)
    try:
        if executor is not None:
            executor.shutdown(timeout_sec=TEARDOWN_LIMIT_S)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    finally:
        faulthandler.cancel_dump_traceback_later()


def make_executor(kind: str) -> Any:
    """
    Build the executor of a process.

    :param kind: ``events`` (rclpy's EventsExecutor, written in C++: about half the CPU
        per message of the Python one; the single-threaded one where this rclpy lacks it)
        or ``single_threaded``.
    :returns: the executor.
    """
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass
    return SingleThreadedExecutor()


def known_parameters() -> tuple[ParamSpec, ...]:
    """
    Give every parameter a node of the package may be given, rclpy's own included.

    :returns: the specs (the bearing block, the operating point, both nodes' own,
        ``bearings``, and what rclpy declares by itself).
    """
    from spall_estimator.parameters import BEARING_PARAMS, BEARINGS_SPEC, ESTIMATOR_PARAMS
    from spall_estimator.parameters import EXECUTOR_SPEC, OPERATING_PARAMS, ROS_NODE_PARAMS
    from spall_estimator.parameters import SIMULATOR_PARAMS
    return (BEARING_PARAMS + OPERATING_PARAMS + SIMULATOR_PARAMS + ESTIMATOR_PARAMS
            + ROS_NODE_PARAMS + (BEARINGS_SPEC, EXECUTOR_SPEC))


def check_parameter_files(node: Node, files: Sequence[str]) -> None:
    """
    Validate every parameter file given to a node with the strict loader.

    rcl merges several ``--params-file`` and keeps an earlier value where a later file
    gives one of another type, silently; each file is therefore checked on its own, its
    sections that apply to this node merged as rcl merges them.

    :param node: the node (its fully qualified name selects the sections).
    :param files: the paths, in order.
    :raises ValueError: naming the file and the key that is unknown or mistyped.
    """
    from spall_estimator.config import node_parameters_of_file, validate
    from spall_estimator.errors import ConfigError
    fqn = node.get_fully_qualified_name()
    specs = known_parameters()
    for path in files:
        try:
            values = node_parameters_of_file(path, fqn)
            values = {k: v for k, v in values.items() if not k.startswith('qos_overrides.')}
            validate(values, (), specs, source=f'parameter file {path}')
        except ConfigError as err:
            raise ValueError(str(err)) from err


def declare_bearing_node(node: Node, own: Sequence[ParamSpec], defaults: dict[str, Any],
                         files: Sequence[str] = ()) -> dict[str, Any]:
    """
    Declare the shared bearing and operating-point parameters, then the node's own.

    Defaults of the shared block come from ``config/table1.yaml`` (the single source of
    the default bearing). Every parameter file is first checked with the strict loader;
    a key that no node of the package (nor rclpy itself) knows is refused, naming it.

    :param node: the node.
    :param own: the node's own specs.
    :param defaults: their defaults.
    :param files: the node's ``--params-file`` paths, checked one by one.
    :returns: every value by name.
    :raises ValueError: for an unknown key, a mistyped value or a value out of range.
    """
    from spall_estimator.config import derive_bearing_values, load_config
    from spall_estimator.config import OPTIONAL_BEARING_PARAMS, REQUIRED_BEARING_PARAMS
    from spall_estimator.parameters import BEARING_PARAMS, DERIVED_BEARING_PARAMS
    from spall_estimator.parameters import OPERATING_PARAMS
    check_parameter_files(node, files)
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
    known = {s.name for s in known_parameters()} | own_by_rclpy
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
