"""Controllers that misbehave on purpose, for the agent's fault handling tests."""
