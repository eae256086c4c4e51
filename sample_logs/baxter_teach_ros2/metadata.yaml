rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 38989114185
  files:
  - duration:
      nanoseconds: 38989114185
    message_count: 4680
    path: baxter_teach_ros2.mcap
    starting_time:
      nanoseconds_since_epoch: 1401667200001258613
  message_count: 4680
  relative_file_paths:
  - baxter_teach_ros2.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1401667200001258613
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 4680
    topic_metadata:
      name: /robot/joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  version: 9
