# The simplest scene: no obstacles and no world rectangle; the path is a straight line.
name: open_field
start: [0.0, 0.0]
goal: [4.0, 3.0]
