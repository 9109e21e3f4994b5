"""``sportscal-main-job``: a match bag played through the detector and calibrator nodes.

* :mod:`.job_setup`: what runs (sport, detector, databases, parameter file, camera topic);
* :mod:`.processes`: the job's ROS environment and the node, player and recorder processes;
* :mod:`.collector`: the rclpy receiver of the nodes' outputs -> a
  :class:`sportscal_ros.review.recording.Recording`;
* :mod:`.cli`: the command (``main``).

Scoring, report and review drawings are :mod:`sportscal_ros.review` (pure scoring, shared
with ``sportscal-bag review``). Importing this package imports nothing heavy.
"""
from .cli import main

__all__ = ["main"]
