rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 24430000000
  files:
  - duration:
      nanoseconds: 24430000000
    message_count: 2444
    path: demo_joy.db3
    starting_time:
      nanoseconds_since_epoch: 1767225600000000000
  message_count: 2444
  relative_file_paths:
  - demo_joy.db3
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1767225600000000000
  storage_identifier: sqlite3
  topics_with_message_count:
  - message_count: 2444
    topic_metadata:
      name: /joy
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Joy
      type_description_hash: 
        RIHS01_0d356c79cad3401e35ffeb75a96a96e08be3ef896b8b83841d73e890989372c5
  version: 9
