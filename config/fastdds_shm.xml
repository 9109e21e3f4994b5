<?xml version="1.0" encoding="UTF-8" ?>
<!--
  sportscal default Fast DDS profile (Fast DDS 2.x, rmw_fastrtps_cpp on ROS 2 Jazzy).

  Why: camera frames are several MB each. Fast DDS' built-in shared-memory transport uses
  small segments and drops such frames between processes (seen: 40 of 150 frames lost at
  1280x720, 30 Hz, best-effort). With a 32 MiB SHM segment (port queue capacity 1024) plus a
  UDPv4 transport for other hosts, and the built-in transports off, 150/150 arrived at ~5 ms.

  Limit: a message larger than the segment usually does not arrive, and the publisher gets
  no error (seen with 32 MiB: 5120x2880 and 7680x4320 bgr8 frames vanished). The segment is 128 MiB:
  raw bgr8 frames up to 7680x4320 (99.5 MB) and the detector's mono8 edge images of frames up
  to 8192x8192 (64 MiB) are carried; a raw bgr8 8192x8192 frame (192 MiB) is not: send it as
  sensor_msgs/CompressedImage. Memory: Fast DDS zero-fills the segment of each participant
  when it starts (to map it in: Fast-DDS issue 2573), so every process using this profile
  holds its whole segment, 128 MiB of /dev/shm that counts in its RSS (measured 2026-12-22:
  130 MB of each node's). The calibrator, which sends only poses and overlays, runs with a copy
  of this profile whose segment is 32 MiB (sportscal_ros.calibrator_node.SHM_SEGMENT_BYTES,
  written to $TMPDIR/sportscal-<uid>/ unless FASTRTPS_DEFAULT_PROFILES_FILE names another
  profile than this one). sportscal_ros.dds_profile.largest_message_bytes() reads the limit
  from here; the detector counts frames the middleware reports lost (skipped.lost_in_transport)
  and sportscal-bag play warns about messages over the limit (msg_docs/detector.md).

  sportscal_ros.dds_profile.ensure_fastdds_profile() points FASTRTPS_DEFAULT_PROFILES_FILE
  (and FASTDDS_DEFAULT_PROFILES_FILE) at this file before rclpy.init(), unless the user has
  set either variable. To use it for other ROS processes (ros2 bag play, rviz ...):
    export FASTRTPS_DEFAULT_PROFILES_FILE=<this file>
  Installed copy: <prefix>/share/sportscal_ros/config/fastdds_shm.xml
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sportscal_shm</transport_id>
        <type>SHM</type>
        <!-- 128 MiB = 134217728 bytes: the largest message carried (see the limit above) -->
        <segment_size>134217728</segment_size>
        <port_queue_capacity>1024</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>sportscal_udpv4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="sportscal_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>sportscal_shm</transport_id>
          <transport_id>sportscal_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
