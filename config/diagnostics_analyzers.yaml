# diagnostic_aggregator analyzers for rqt_robot_monitor (which shows /diagnostics_agg): one
# "Crop row" group with the four nodes' statuses (names '<node>: <task>', default namespace).
# Ubuntu Noetic: rosrun diagnostic_aggregator aggregator_node _analyzers:=... or load this file
# under /diagnostic_aggregator/analyzers. Debian 12 ships no diagnostic_aggregator and no
# rqt_robot_monitor: there, read /diagnostics with `rostopic echo /diagnostics` (untested here).
analyzers:
  croprow:
    type: diagnostic_aggregator/GenericAnalyzer
    path: Crop row
    contains: ['segmentation:', 'row_detector:', 'controller:', 'row_state_machine:']
    expected: ['segmentation: crop_row_mask', 'row_detector: crop_row',
               'controller: follow twist', 'row_state_machine: cmd_vel']
    timeout: 5.0
