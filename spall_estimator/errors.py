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

"""Exception classes of spall_estimator; the library raises them, nodes and commands report."""


class SpallEstimatorError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(SpallEstimatorError, ValueError):
    """A configuration file or value is missing, mistyped, unknown or non-physical."""


class DomainError(SpallEstimatorError, ValueError):
    """An input lies outside the range where a model of the paper is valid."""


class FrameError(SpallEstimatorError, ValueError):
    """An acceleration frame does not follow the frame format."""


class BagError(SpallEstimatorError):
    """A bag is missing, unreadable, damaged or holds no usable acceleration."""


class RecordingError(SpallEstimatorError):
    """A recording (WAV, CSV, NPY, MAT) is missing, unreadable, truncated or lacks a channel."""
