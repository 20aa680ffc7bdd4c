"""Camera perception: AprilTag detection, object pose on the grasp plane, Q0 placement advice.

Plain Python (OpenCV + numpy), no ROS: the `apriltag_pose` node and `certgrasp detect` are
thin shells over `pipeline.py`'s functions.
"""
