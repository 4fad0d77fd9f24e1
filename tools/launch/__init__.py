"""Starting runs: ``zencbf run`` and the pieces it is made of.

Modules, one job each:

* :mod:`tools.launch.run`: ``zencbf run``: router, recorder, world and one agent process
  per robot; supervision, the per-robot table, exit codes.
* :mod:`tools.launch.router`: ``zencbf router``: a Zenoh router.
* :mod:`tools.launch.controllers`: ``--variant``/``--set`` applied to a whole scenario and
  every robot's controller checked before anything starts.
* :mod:`tools.launch.local`: :func:`~tools.launch.local.run_local`, a scenario in one
  process without Zenoh (the same physics, LiDAR and controllers; the world's summary).
* :mod:`tools.launch.scenarios`: ``zencbf scenarios``: list and check scenario files.
* :mod:`tools.launch.scenario_gen`: ``zencbf scenario swap``: print a generated scenario.
"""
