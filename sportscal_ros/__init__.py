"""ROS 2 layer of sportscal: thin rclpy nodes over sportscal_core, message conversion, bag tools.

Submodules are imported explicitly (``from sportscal_ros.image_conversion import ...``); this
package's ``__init__`` imports nothing, so ``import sportscal_ros`` never loads rclpy.
"""
