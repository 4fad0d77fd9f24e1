"""Benchmarks (``zencbf bench ...``: speed and memory targets live here, never in timed
tests) and the fidelity check against the published implementation.

Modules, one job each:

* :mod:`tools.bench.command`: ``zencbf bench``: the benchmark table.
* :mod:`tools.bench.filter`: one filter step over a step-vector file.
* :mod:`tools.bench.world`: one world step (physics and every scan) for N robots.
* :mod:`tools.bench.codec`: encoding and decoding the wire messages.
* :mod:`tools.bench.record`: recorder throughput.
* :mod:`tools.bench.run`: whole distributed runs: wall time, real-time factor, latency.
* :mod:`tools.bench.scale`: what each robot costs, N = 4 .. 128 agent processes.
* :mod:`tools.bench.null_controller`: a controller answering zero, the stack's cost
  without a filter (``bench scale --controller``).
* :mod:`tools.bench.view`: the viewer's update cost.
* :mod:`tools.bench.headline`: every headline number in one table (``zencbf bench all``).
* :mod:`tools.bench.verify_steps`: ``zencbf verify-steps``: the published step vectors
  replayed open loop through the filter.
"""
