"""Interface contract: state layout, topics and QoS, message conversions, MCAP bags. Only the modules named *node*, convert, bag and topics import ROS."""
