"""The deadlock suite.

Modules, one job each:

* :mod:`tools.suite.families`: scenario families, deterministic generators
  ``seed -> scenario`` with placement checks.
* :mod:`tools.suite.suite`: ``zencbf suite``: families x controllers through the stack or
  in process; the table, the JSON, the progress bar.
* :mod:`tools.suite.orca`: the ORCA baseline (``--baseline orca``, pyrvo): an oracle with
  the exact states of its neighbours.
"""
