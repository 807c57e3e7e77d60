"""The object library: schema, catalogue, geometry and mass properties, MuJoCo bodies."""

from handover_sim.objects.spec import ContactSpec, GraspSpec, HumanGraspSpec, ObjectSpec, PartSpec

__all__ = [
    "add_object_body",
    "object_spec",
    "ContactSpec",
    "GraspSpec",
    "HumanGraspSpec",
    "ObjectSpec",
    "PartSpec",
    "get_object",
    "load_catalog",
]


def __getattr__(name: str):
    # mjcf imports mujoco: loaded on first use so catalogue-only users stay light.
    if name in ("add_object_body", "object_spec"):
        from handover_sim.objects import mjcf

        return getattr(mjcf, name)
    # The catalogue as resolved on this machine: YCB objects take their real scans where a
    # YCB root is in force (--ycb-root / HANDOVER_SIM_YCB_ROOT), else exactly catalog.py's.
    # ycb imports trimesh and scipy: loaded on first use too.
    if name in ("get_object", "load_catalog"):
        from handover_sim.objects import ycb

        return getattr(ycb, name)
    raise AttributeError(f"module 'handover_sim.objects' has no attribute {name!r}")
