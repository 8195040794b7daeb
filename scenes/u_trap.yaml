# A U-shaped wall opening towards the start: classic APF stops inside the U,
# the improved method escapes (Section III.B) and the shortening cuts the detour.
# Plan it offline:  apf-dwa-plan scenes/u_trap.yaml --method both --png u_trap.png
name: u_trap_file
description: U-shaped trap of nine obstacles of radius 0.5 m opening towards the start.
start: [1.0, 5.0]            # m
goal: [9.0, 5.0]             # m
obstacles:                   # circles [x, y, r] in m, the node's convention
  - [6.0, 3.0, 0.5]
  - [6.0, 4.0, 0.5]
  - [6.0, 5.0, 0.5]
  - [6.0, 6.0, 0.5]
  - [6.0, 7.0, 0.5]
  - [5.0, 3.0, 0.5]
  - [4.0, 3.0, 0.5]
  - [5.0, 7.0, 0.5]
  - [4.0, 7.0, 0.5]
world_bounds: [0.0, 0.0, 10.0, 10.0]   # [xmin, ymin, xmax, ymax] in m
trap: true                   # classic APF is expected to fail here
