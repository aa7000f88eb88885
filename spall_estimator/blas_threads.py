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
One BLAS thread for the package's executables, set before numpy is imported.

The core's matrix products are small and serial (a bootstrap of a hundred resampled
ensembles, a decay fit's QR); OpenBLAS's worker threads, one per core, spin after every
one of them, and on a loaded machine (a simulator beside the estimator, many bearings,
any other work) they wait for each other: a noisy stream's offline estimate ran 35 x
real time with them and 92 x with one thread on two busy cores, the 1024-sample frame's
99th percentile 25 ms against 7.6 ms (BENCHMARKS.md). This module imports nothing
heavy, so the executables' packages can call it first.
"""

import os

#: the thread-count variables of the BLAS libraries numpy and scipy may load
VARIABLES = ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')


def use_one_blas_thread() -> None:
    """Ask for one BLAS thread unless the environment already says how many."""
    for name in VARIABLES:
        os.environ.setdefault(name, '1')
