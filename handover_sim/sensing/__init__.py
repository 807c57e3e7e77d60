"""sensing: what the robot senses (docs/robot.md §4) — the wrist F/T sensor and the load L
(`ft`), the momentum observer (`observer`), the camera's hand estimate (`camera`),
their settings (`config`) and what a policy sees (`observation`).

Policies see only these outputs, never simulator ground truth.
"""
