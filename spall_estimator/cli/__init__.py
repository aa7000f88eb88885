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
The ``spall-estimator`` command line, a thin adapter over the core.

Like the nodes it uses one BLAS thread unless the environment says otherwise
(:mod:`spall_estimator.blas_threads`); this runs before numpy is imported.
"""

from spall_estimator.blas_threads import use_one_blas_thread

use_one_blas_thread()
