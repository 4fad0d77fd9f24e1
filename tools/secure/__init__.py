"""Access control for runs.

Modules, one job each:

* :mod:`tools.secure.config`: per-run logins, the router's ACL and every role's Zenoh
  config (``zencbf run --secure``).
* :mod:`tools.secure.cli`: ``zencbf secure-config``: the same files for hand-started runs.
"""
