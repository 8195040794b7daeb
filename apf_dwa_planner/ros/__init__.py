"""
The ROS 2 layer: the planner node, its parameters, message conversions and the one client.

* :mod:`~apf_dwa_planner.ros.node`: :class:`PlannerNode` (wiring) and ``main`` (the
  ``planner`` executable).
* :mod:`~apf_dwa_planner.ros.parameters`: the node's parameter schema and its owner.
* :mod:`~apf_dwa_planner.ros.conversions`, :mod:`~apf_dwa_planner.ros.markers`,
  :mod:`~apf_dwa_planner.ros.status`: messages to and from plain values (poses, paths,
  circles, maps), the obstacle store, the ``planning_status`` message.
* :mod:`~apf_dwa_planner.ros.client`: :class:`PlannerProcess` and :class:`PlannerClient`.
* :mod:`~apf_dwa_planner.ros.map_publisher`: the ``map_publisher`` process, one latched map
  read by a loader the tools layer passes.

The interface (topics, QoS, frames, services, parameters) is described once, in
``apf_dwa_msgs_notes/README.md``. Nothing is imported here, so that importing one module
does not load the others.
"""
