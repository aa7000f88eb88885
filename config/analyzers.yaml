# diagnostic_aggregator analyzers for the spall estimator's statuses, one group per bearing.
# Start the aggregator with this file:
#   ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file analyzers.yaml
# Each estimator node names its statuses "<namespace>/<node>: <task>" (diagnostic_updater's
# "<node>: <task>" with the node's namespace, so the bearings of one drivetrain differ):
#   wheel_fl/spall_estimator: Input stream      hardware_id wheel_fl
#   wheel_fl/spall_estimator: Spall estimate    hardware_id wheel_fl
# and this file shows them as /Drivetrain/Bearings/wheel_fl/spall_estimator: Input stream,
# ... One GenericAnalyzer per bearing: copy an entry for each name of your "bearings" list.
# A single estimator in the root namespace ("spall_estimator: ...") lands in Bearings/other.
analyzers:
  ros__parameters:
    path: Drivetrain
    bearings:
      type: diagnostic_aggregator/AnalyzerGroup
      path: Bearings
      analyzers:
        wheel_fl:
          type: diagnostic_aggregator/GenericAnalyzer
          path: wheel_fl
          startswith: ['wheel_fl/spall_estimator']
          timeout: 5.0
        wheel_fr:
          type: diagnostic_aggregator/GenericAnalyzer
          path: wheel_fr
          startswith: ['wheel_fr/spall_estimator']
          timeout: 5.0
        wheel_rl:
          type: diagnostic_aggregator/GenericAnalyzer
          path: wheel_rl
          startswith: ['wheel_rl/spall_estimator']
          timeout: 5.0
        wheel_rr:
          type: diagnostic_aggregator/GenericAnalyzer
          path: wheel_rr
          startswith: ['wheel_rr/spall_estimator']
          timeout: 5.0
        other:
          type: diagnostic_aggregator/GenericAnalyzer
          path: other
          startswith: ['spall_estimator']
          timeout: 5.0
