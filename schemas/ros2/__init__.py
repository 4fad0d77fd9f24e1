"""What ROS 2's Zenoh middleware (rmw_zenoh_cpp) puts on Zenoh, computed from ``schemas/msg``.

- ``schemas.ros2.typehash``: REP 2011 type descriptions and their RIHS01 hashes.
- ``schemas.ros2.names``: DDS type names, ROS topic names and rmw_zenoh data keys
  ``<domain>/<topic>/<pkg>::msg::dds_::<Type>_/RIHS01_<hex>``.
- ``schemas.ros2.attachment``: the 33-byte attachment every rmw_zenoh sample carries.
- ``schemas.ros2.graph``: the ``@ros2_lv`` liveliness tokens (NN, MP, MS), QoS strings, GIDs.
- ``schemas.ros2.node``: one ROS node on a Zenoh session: publishers and subscriptions
  that declare their graph tokens and attach what rmw_zenoh attaches.
"""
