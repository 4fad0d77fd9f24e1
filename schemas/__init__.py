"""Messages on the wire: ROS 2 .msg definitions, the CDR codec and the Zenoh key layout.

- ``schemas/msg/<package>/<Type>.msg``: the definitions, the one source of truth.
- ``schemas.definitions``: ``ALL_TYPES``, ``msg_text``, ``ros2msg_definition`` (MCAP schemas).
- ``schemas.messages``: one dataclass per type (``LaserScan``, ``FilterRecord``, ...).
- ``schemas.codec``: ``encode(msg) -> bytes``, ``decode(cls_or_type_name, data)``,
  ``DecodeError``; CDR little-endian, byte-identical to rmw.
- ``schemas.keys``: ``robot_key``, ``world_key``, ``parse_key``, ``message_type_for_topic``,
  the robot-name rule; and the helpers of ``schemas.helpers`` (``pose_msg``, ``yaw_of``, ...).
- ``schemas.wire``: the two wires behind one interface: ``bridge`` (the layout of
  ``schemas.keys``) and ``ros2`` (rmw_zenoh's keys, attachments and graph tokens,
  ``schemas.ros2``); ``make_wire``, ``wire_from_args``.
- ``schemas.strategies``: hypothesis strategies for every type (tests only).
"""
