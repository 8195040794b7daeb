"""Improved artificial potential field planner (Hu et al. 2019) for ROS 2 Jazzy."""

__version__ = '0.1.0'
