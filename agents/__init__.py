"""Per-robot safety filter: the IB-CE-CBFQP of the seed paper, and the agent process."""
