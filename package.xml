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

  <!-- ROS packages the nodes, bag tools and launch file import. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <!-- Third-party Python packages with a rosdep key. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <!-- No rosdep key (or none at a version that works here) for these: after `rosdep install`,
       run `pip install -r requirements.txt`, which pins them. test/test_packaging.py reads the
       "pip:" lines below and checks them against the imports and requirements.txt.
       pip: torch (torch==2.13.0, the CPU build; an open `torch` pulls a multi-GB CUDA build)
       pip: numba (compiles the refinement's inner loop)
       pip: mcap (the bag store's MCAP reader/writer)
       pip: rosbags (rosbag2 bags and message types; brings lz4 and backports.zstd) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
