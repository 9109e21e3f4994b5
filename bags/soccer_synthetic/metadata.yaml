rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    camera_center_m: 52.583,-40.985,19.113
    fps: '25'
    generator: sportscal-bag make-bundled (sportscal_core.synth)
    image_size: 1280x720
    jpeg_quality: '75'
    prior: worldcup
    seed: '2031'
    sport: soccer
    style_seed: '6'
  duration:
    nanoseconds: 9960000000
  files:
  - duration:
      nanoseconds: 9960000000
    message_count: 750
    path: soccer_synthetic.mcap
    starting_time:
      nanoseconds_since_epoch: 1718452800000000000
  message_count: 750
  relative_file_paths:
  - soccer_synthetic.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1718452800000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 250
    topic_metadata:
      name: /camera/image/compressed
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/CompressedImage
      type_description_hash: 
        RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a
  - message_count: 250
    topic_metadata:
      name: /ground_truth/camera_pose
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 250
    topic_metadata:
      name: /ground_truth/camera_info
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/CameraInfo
      type_description_hash: 
        RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275
  version: 9
