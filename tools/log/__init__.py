"""Recording and reading runs.

Modules, one job each:

* :mod:`tools.log.recorder`: the MCAP recorder: wire bytes as they arrive, loss accounting
  from the publishers' sequence numbers.
* :mod:`tools.log.record`: ``zencbf record``.
* :mod:`tools.log.mcap_read`: robust MCAP reading (no seeking; a killed writer's file too).
* :mod:`tools.log.recover`: ``zencbf recover``: a broken file rewritten into a complete one.
* :mod:`tools.log.replay`: ``zencbf replay``: a log republished over Zenoh at its timing.
* :mod:`tools.log.runlog`: a log as per-robot time series (``RunLog``, ``load_run``).
* :mod:`tools.log.report`: ``zencbf report``: the run's summary recomputed from its log
  (:mod:`world.outcome`).
* :mod:`tools.log.plot`: ``zencbf plot``: the paper's figures from a log.
"""
