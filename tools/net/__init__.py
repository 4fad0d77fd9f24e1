"""Real networks on one machine: the network test bench and the chaos soak.

Modules, one job each:

* :mod:`tools.net.netlab`: network namespaces with veth links, nftables loss and
  partitions, two linked routers; runs a scenario with its agents in another namespace.
* :mod:`tools.net.delay_relay`: a TCP relay that holds each chunk for a delay (with
  jitter) and keeps order, for delay where the kernel has no ``tc netem``.
* :mod:`tools.net.chaos`: ``zencbf chaos``: a bounded soak (agents killed, router and
  recorder restarted) checked for contacts and the recordings' loss accounting.

``zencbf bench network`` (:mod:`tools.bench.network`) sweeps delay and loss with them.
"""
