# Parameters of the apf_dwa_planner node, every one at its default.
# Generated from the schema by `python -m apf_dwa_planner.tools.paramdoc --yaml`;
# edit apf_dwa_planner/{core/config.py,ros/parameters.py}, not this file.
# Use: ros2 run apf_dwa_planner planner --ros-args --params-file config/planner.yaml
apf_dwa_planner:
  ros__parameters:
    # Attractive gain k_att of eqs. (1)-(2) [1/s^2]. double: 1e-09 to 1e+06 1/s^2
    k_att: 5.0
    # Repulsive gain k_rep of the classic repulsive field [m^3/s^2]. double: 0 to 1e+06 m^3/s^2
    k_rep: 15.0
    # Length of one planning step (Stepsize); radius of the escape circle [m]. double: 0.0001
    # to 10 m
    step_size: 0.1
    # Influence distance rho_0 of one obstacle, measured from its surface [m]. double: 0.001 to
    # 1000 m
    rho_0: 2.0
    # Distance d_0 beyond which the attractive force is constant, eq. (2) [m]. double: 0.001 to
    # 1000 m
    d_0: 2.0
    # Clamp dist(x,y)_max of the escape score dist term, eq. (3) [m]. double: 0.001 to 1000 m
    dist_max: 2.0
    # Half-width of the rectangle around a segment (Section IV); the clearance every path point
    # and segment keeps from obstacle surfaces [m]. double: 0 to 10 m
    safety_margin: 0.2
    # Number of escape candidates on the circle of radius step_size. integer: 8 to 100000
    num_candidates: 360
    # The robot steps straight onto the goal from within this distance; must be >= step_size
    # [m]. double: 0.0001 to 100 m
    goal_tolerance: 0.1
    # Largest number of planning steps computed (APF steps, look-aheads and escape steps)
    # before NO_VALID_PATH. integer: 1 to 10000000
    max_iterations: 10000
    # Wall-clock budget of one plan before TIMEOUT [s]. double: 0.0001 to 3600 s
    timeout: 1.0
    # World rectangle [xmin, ymin, xmax, ymax]; empty for none [m]. double_array: empty, or
    # [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax
    world_bounds: []
    # Path shortening: taut (the default: the farthest pass pulled tight round the obstacles
    # inflated by safety_margin, vertices off the raw points), paper (the greedy pass of
    # Section IV), farthest (jump to the farthest clear point), optimal (shortest subsequence
    # of the raw points). string: one of: paper, farthest, optimal, taut
    shortening: 'taut'
    # Escape from local minima: auto (boundary among circles, navigation on a map), paper (the
    # paper's Section III.B: move to the best point of the score G until the potential is below
    # the minimum's; may fail in deep traps), boundary (round the obstacles, Bug2 family; G
    # picks the side), navigation (down the navigation function of a grid, APF again where it
    # makes headway). string: one of: auto, paper, boundary, navigation
    escape: 'auto'
    # A local minimum is declared when a step returns within step_size/2 of one of this many
    # previous points. integer: 2 to 100000
    oscillation_window: 20
    # Frame of goals, start, obstacle markers and paths; goals in another frame are refused
    # (FRAME_MISMATCH), an empty frame is taken as this one. string: read only (set at start-
    # up)
    frame_id: 'map'
    # Start [x, y] of the plans until a pose comes (pose, odom, initialpose); the newest of
    # these and of a set of start is the start of every plan [m]. double_array: two finite
    # numbers [x, y]
    start: [0.0, 0.0]
    # Circles always present besides the markers, [x1, y1, r1, x2, y2, r2, ...] [m].
    # double_array: a multiple of 3 numbers, every radius > 0
    static_obstacles: []
    # Planning method: improved (APF with the escape from local minima, see escape) or classic
    # (plain APF, fails at a local minimum). string: one of: improved, classic
    method: 'improved'
    # Replan to the active goal and publish again when the obstacles (markers,
    # static_obstacles, the map) change. bool
    replan_on_obstacle_change: true
    # A cell of the map (nav_msgs/OccupancyGrid on map) whose occupancy value (0..100, percent)
    # is at or above this is an obstacle; below it the cell is free. integer: 1 to 100
    occupied_threshold: 65
    # Whether the unknown cells (-1) of the map are obstacles; false (the setting for
    # exploration): they are free, except those that touch an occupied cell (the hidden side of
    # a wall). bool
    unknown_is_obstacle: true
    # Once a pose stream (pose, odom) has been seen, a start older than this is not used: the
    # plan ends START_UNKNOWN; 0: no limit [s]. double: 0 to 3600 s
    pose_timeout: 1.0
    # Replan the active goal from the newest pose every this many s while a pose stream is
    # fresh; 0: only on events (goal, obstacle or map change) [s]. double: 0 to 3600 s
    replan_period: 1.0
    # While a pose stream is fresh, a replan replaces the published path only when the current
    # one (trimmed at the robot) is blocked or the new one is shorter by more than this share
    # of the rest of the current one. double: 0 to 1
    replan_hysteresis: 0.1
    # The first pose this close to the goal ends it: result ARRIVED, empty paths, no more
    # replans [m]. double: 0 to 1000 m
    arrival_tolerance: 0.25
    # Publish planning_markers (local minima, escape segments, hit points) after each plan.
    # bool
    planning_markers: true
