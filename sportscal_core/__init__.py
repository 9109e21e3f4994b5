"""sportscal core: pure-Python sports camera calibration (never imports rclpy)."""
