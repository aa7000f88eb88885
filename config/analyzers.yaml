# diagnostic_aggregator analyzers for the spall estimator's statuses. Start the aggregator
# with this file (ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file ...)
# to see every bearing's "spall_estimator: ..." statuses grouped under Drivetrain/Bearings.
analyzers:
  ros__parameters:
    path: Drivetrain
    bearings:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Bearings
      startswith: ['spall_estimator']
      timeout: 5.0
