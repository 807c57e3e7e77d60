"""One handover trial: `job` (what a trial needs, resolved at planning), `loop` (the scene
and the step loop), `frame` (what recorders see each step), `outcome` (where a trial's
outcome is decided), `result` (the result and its row), `run` (run one job)."""
