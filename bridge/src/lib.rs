//! The ROS 2 / iceoryx2 bridge (see issue "Bridge").
