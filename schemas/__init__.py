"""Messages on the wire: ROS 2 .msg definitions, the CDR codec and the Zenoh key layout."""
