"""rig: the robot as a trial drives it — the assembly of the robot (`handover_sim.robot`)
and what it senses (`handover_sim.sensing`) on one compiled scene (`robot_rig.RobotRig`),
its compiled 1 kHz step (`step`), the force peaks (`peaks`) and the self-checks (`checks`).
"""
