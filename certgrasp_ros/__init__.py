"""Certified grasping for a dual-arm ABB YuMi, after Aceituno-Cabezas, Ballester and Rodriguez.

The core (geometry, planner, verifier, kinematics, perception, execution) is plain Python;
`certgrasp_ros.nodes` holds the thin ROS 2 wrappers.
"""

__version__ = "0.1.0"
