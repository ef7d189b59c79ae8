rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 4190000000
  files:
  - duration:
      nanoseconds: 4190000000
    message_count: 1176
    path: teacher_demo.mcap
    starting_time:
      nanoseconds_since_epoch: 8630000000
  message_count: 1176
  relative_file_paths:
  - teacher_demo.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 8630000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 392
    topic_metadata:
      name: /fri/tcp_pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 392
    topic_metadata:
      name: /fri/joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 392
    topic_metadata:
      name: /fri/wrench
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  version: 9
