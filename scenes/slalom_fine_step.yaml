# Planner parameters can travel with the scene: any PlannerConfig field (= ROS parameter
# name) under `parameters`. Here a finer step and the farthest-visible shortening.
name: slalom_fine_step
description: Three staggered obstacles in a 10 m x 5 m strip, planned with a 0.05 m step.
start: [0.5, 2.5]
goal: [9.5, 2.5]
obstacles:
  - [3.0, 2.8, 0.6]
  - [5.0, 2.0, 0.6]
  - [7.0, 2.9, 0.6]
world_bounds: [0.0, 0.0, 10.0, 5.0]
parameters:
  step_size: 0.05
  goal_tolerance: 0.1
  shortening: farthest
