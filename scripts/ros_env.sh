# Sourced by the README commands: keep every DDS participant they start on this machine and
# in a domain of its own, so no traffic leaves the host and parallel runs do not meet.
# (The test fixtures in test/conftest.py do the same for pytest.)
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${SPALL_ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}"
