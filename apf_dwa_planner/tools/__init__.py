"""
The tools layer: everything a user or a developer runs around the planner, but not the planner.

* :mod:`~apf_dwa_planner.tools.cli`: ``apf-dwa-plan``, one scene planned offline (no ROS),
  on a map_server map too (:mod:`~apf_dwa_planner.tools.map_input`).
* :mod:`~apf_dwa_planner.tools.demo`: ``make demo``, the built-in scenes through the ROS node,
  with :mod:`~apf_dwa_planner.tools.demo_session` (the ROS side),
  :mod:`~apf_dwa_planner.tools.demo_report` (comparison with the core, table, pictures) and
  :mod:`~apf_dwa_planner.tools.demo_maps` (the map scenes).
* :mod:`~apf_dwa_planner.tools.plotting`: paper-style pictures of plans, with
  :mod:`~apf_dwa_planner.tools.map_layer` (the occupancy grid under the paths).
* :mod:`~apf_dwa_planner.tools.map_io`: map_server maps (YAML + PGM/PNG/BMP) read by
  map_server's rules, with :mod:`~apf_dwa_planner.tools.images` (the images, read by Pillow)
  and :mod:`~apf_dwa_planner.tools.map_save` (written as map_saver does); the example office
  map in ``tools/data``.
* :mod:`~apf_dwa_planner.tools.scene_io`: scene files (YAML, JSON) and the one validation of
  planner parameter overrides (:func:`~apf_dwa_planner.tools.scene_io.planner_config`).
* :mod:`~apf_dwa_planner.tools.scenes`, :mod:`~apf_dwa_planner.tools.reference` (with
  :mod:`~apf_dwa_planner.tools.tangents`): evaluation fixtures, the built-in and seeded
  scenes and the exact shortest path the benchmarks measure against.
* :mod:`~apf_dwa_planner.tools.paramdoc`: ``config/planner.yaml`` and the README's
  parameter table, generated from the parameter schema.
* :mod:`~apf_dwa_planner.tools.map_publisher`: ``map_publisher``, a map_server map published
  on ``map`` (for a venv without Nav2's map_server).

The layer imports :mod:`apf_dwa_planner.core`, the one ROS client
(:mod:`apf_dwa_planner.ros.client`), the parameter schema of
:mod:`apf_dwa_planner.ros.parameters` and the map publisher's process
(:mod:`apf_dwa_planner.ros.map_publisher`), nothing else of the node; only the demo's ROS
side, the client and the map publisher's process import rclpy.
"""
