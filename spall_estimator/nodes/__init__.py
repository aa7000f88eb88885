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
ROS 2 nodes: thin rclpy adapters over the ROS-free core.

A node's numerical work is small and serial; OpenBLAS's worker threads (two here) spin
after every small matrix product, which cost a node 1.5-5% of a core for nothing
(BENCHMARKS.md, issue 14). So the nodes use one BLAS thread unless the environment says
otherwise; this runs before numpy is imported.

Run as one of the package's executables, a SIGINT or SIGTERM that arrives while the
executable is still importing (several seconds on a loaded machine) ends it at once
with exit code 0, as ``ros2 launch`` expects of a clean stop; ``spin_node`` takes over
once rclpy is initialised.
"""

import os
import signal
import sys

from spall_estimator.blas_threads import use_one_blas_thread

EXECUTABLES = ('simulator', 'estimator', 'replay', 'record')

use_one_blas_thread()


#: signals that arrived while the executable was starting (kept even if some library's
#: bare ``except`` swallows the SystemExit below; spin_node honours them)
STOP_REQUESTED: list = []


def _stop_while_starting(signum, frame):
    STOP_REQUESTED.append(signum)
    raise SystemExit(0)


if os.path.basename(sys.argv[0] if sys.argv else '') in EXECUTABLES:
    for _sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(_sig, _stop_while_starting)
