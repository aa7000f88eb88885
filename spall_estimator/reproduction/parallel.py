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
Run independent tasks serially, over the local cores, or on a Dask cluster.

Results come back in task order and are the same whichever way they ran (the
simulations are deterministic), so a sweep sent to a cluster matches the serial run
exactly.
"""

from __future__ import annotations

from concurrent.futures import as_completed, ProcessPoolExecutor
from typing import Any, Callable, Sequence

from spall_estimator.cli.progress import Progress
from spall_estimator.errors import SpallEstimatorError


def run_tasks(func: Callable[[Any], Any], tasks: Sequence[Any], workers: int = 1,
              scheduler: str | None = None, label: str = 'tasks',
              show_progress: bool = True) -> list[Any]:
    """
    Apply ``func`` to every task.

    :param func: a picklable function of one argument.
    :param tasks: the arguments.
    :param workers: local processes (1: in this process).
    :param scheduler: address of a Dask distributed scheduler (``tcp://host:8786``); if set,
        the tasks go there instead of the local cores.
    :param label: what the progress bar calls the job.
    :param show_progress: draw a progress bar on stderr.
    :returns: the results, in task order.
    :raises SpallEstimatorError: if the scheduler cannot be reached or Dask is missing.
    """
    progress = Progress(len(tasks), label, enabled=show_progress, unit='tasks')
    results: list[Any] = [None] * len(tasks)
    if scheduler:
        try:
            from distributed import as_completed as dask_completed, Client
        except ImportError as err:
            raise SpallEstimatorError('--scheduler needs Dask distributed: pip install '
                                      'distributed') from err
        try:
            client = Client(scheduler, timeout=20)
        except (OSError, TimeoutError) as err:
            raise SpallEstimatorError(f'cannot reach the Dask scheduler at {scheduler}: '
                                      f'{err}') from err
        try:
            futures = client.map(func, list(tasks), pure=False)
            index = {f.key: k for k, f in enumerate(futures)}
            for done, future in enumerate(dask_completed(futures), 1):
                results[index[future.key]] = future.result()
                progress.update(done)
        finally:
            client.close()
        return results
    if workers <= 1:
        for k, task in enumerate(tasks):
            results[k] = func(task)
            progress.update(k + 1)
        return results
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(func, task): k for k, task in enumerate(tasks)}
        for done, future in enumerate(as_completed(futures), 1):
            results[futures[future]] = future.result()
            progress.update(done)
    return results
