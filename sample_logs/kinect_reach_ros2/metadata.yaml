rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 21032930744
  files:
  - duration:
      nanoseconds: 21032930744
    message_count: 9345
    path: kinect_reach_ros2.mcap
    starting_time:
      nanoseconds_since_epoch: 1448928000001000000
  message_count: 9345
  relative_file_paths:
  - kinect_reach_ros2.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1448928000001000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 9345
    topic_metadata:
      name: /tf
      offered_qos_profiles: []
      serialization_format: cdr
      type: tf2_msgs/msg/TFMessage
      type_description_hash: 
        RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087
  version: 9
