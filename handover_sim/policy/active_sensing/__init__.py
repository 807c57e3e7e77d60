"""policy/active_sensing."""
