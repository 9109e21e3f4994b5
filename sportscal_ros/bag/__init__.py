"""Bag tools for sportscal: rosbag2 bags (MCAP storage, metadata version 9) on ``rosbags``.

* :mod:`.store`: reading and writing (shared by all tools; no rclpy needed);
* :mod:`.record`, :mod:`.play`: rclpy recorder and player;
* :mod:`.info`: what is in a bag;
* :mod:`.from_video`: a match video (MP4, ...) -> bag of JPEG CompressedImage frames;
* :mod:`.make_bundled`: generator of the bundled synthetic match bags in ``bags/``.

The command line is ``sportscal-bag`` (:mod:`sportscal_ros.cli`). Importing this package
imports nothing heavy.
"""
