<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sportscal_ros</name>
  <version>0.1.0</version>
  <description>
    Sports-camera calibration: PTZ camera pose from broadcast frames (field-marking detection,
    feature-pose database retrieval, Lucas-Kanade refinement, tracking) as ROS 2 nodes over a
    pure-Python core (sportscal_core).
  </description>
  <maintainer email="sportscal@example.com">sportscal maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
