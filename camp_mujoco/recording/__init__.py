"""Recording a policy's rollout: decision-by-decision rollouts (`rollout`), video export
(`video`), MCAP logs with Foxglove schemas (`mcap_log`, `foxglove_schemas`). It sits above
the experiments (it builds policies from their checkpoints) and below the ``camp`` command."""
