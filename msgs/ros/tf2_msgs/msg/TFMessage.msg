# tf2_msgs/msg/TFMessage.msg as in ROS 2 (geometry2): the message of /tf and /tf_static.
geometry_msgs/TransformStamped[] transforms
