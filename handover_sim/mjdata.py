"""A step's contacts (and warnings and state) as compiled code reads them: in place, at
their addresses in MjData.

MuJoCo's Python bindings build new objects on every attribute read (``data.contact``
~0.25 µs, ``data.contact.geom`` ~0.5 µs more), which at 1 kHz cost more than the
kernels that scan the contacts. So a kernel reads them where MuJoCo keeps them: a
`DataTable` holds, for one MjData, the addresses of its ``ncon`` and ``nefc`` and of
its ``contact`` and ``efc_force`` pointers, and the layout of ``mjContact``;
`contact_rows` and `efc_forces` view them (as the bindings' own arrays: the same memory).
It also holds where the warning counts, ``qpos`` and ``qvel`` are (fixed: taken from the
bindings' own views), for `state_fine`.

Where the fields are: ``mjContact``'s layout is measured on the bindings' own arrays (a
probe scene with a contact); ``mjData``'s offsets come from `mujoco.introspect`'s
declaration of the struct (laid out by ctypes, as the C compiler lays it out) and are
checked against the bindings on the probe, in two states. If they do not match (a
MuJoCo whose struct this module misreads), a table points at a shadow copy of the four
values instead, which `DataTable.refresh` fills from the bindings (slower, the same
numbers; `fast` says which).
"""

from __future__ import annotations

import ctypes
import math
from functools import lru_cache
from typing import NamedTuple

import mujoco
import numpy as np
from numba import carray

from handover_sim.numba_ext import f64_at, i32_at, i64_at, kernel

__all__ = ["DATA_TABLE_SIZE", "DataTable", "any_pair", "contact_rows", "efc_forces", "layout", "state_fine"]

# Slots of a data table: addresses of ncon, nefc (int32) and of the contact and
# efc_force pointers; mjContact's size in int32 and in float64 units; the columns of its
# fields in those units; the warning counts (address, stride in int32, kinds), qpos and
# qvel (addresses, sizes).
C_NCON, C_NEFC, C_CONTACT, C_EFC_FORCE, C_INTS, C_DOUBLES = range(6)
C_GEOM, C_FRAME, C_FRICTION, C_DIM, C_EFC_ADDRESS = range(6, 11)
C_WARNINGS, C_WARNING_STRIDE, C_NWARNING, C_QPOS, C_NQ, C_QVEL, C_NV = range(11, 18)
DATA_TABLE_SIZE = 18


@kernel
def contact_rows(c: np.ndarray):
    """The step's contacts: (ncon, the mjContact array as int32 rows, as float64 rows)."""
    n = carray(i32_at(c[C_NCON]), 1)[0]
    base = carray(i64_at(c[C_CONTACT]), 1)[0]
    return n, carray(i32_at(base), (n, c[C_INTS])), carray(f64_at(base), (n, c[C_DOUBLES]))


@kernel
def efc_forces(c: np.ndarray) -> np.ndarray:
    """``data.efc_force`` (nefc)."""
    return carray(f64_at(carray(i64_at(c[C_EFC_FORCE]), 1)[0]), carray(i32_at(c[C_NEFC]), 1)[0])


@kernel
def state_fine(c: np.ndarray) -> int:
    """0: no MuJoCo warning counted and qpos, qvel all finite; 1: a warning; 2: a
    non-finite state (what `Trial._check` raises on)."""
    stride = c[C_WARNING_STRIDE]
    counts = carray(i32_at(c[C_WARNINGS]), (c[C_NWARNING] - 1) * stride + 1)
    for i in range(c[C_NWARNING]):
        if counts[i * stride] != 0:
            return 1
    for array in (carray(f64_at(c[C_QPOS]), c[C_NQ]), carray(f64_at(c[C_QVEL]), c[C_NV])):
        for x in array:
            if not math.isfinite(x):
                return 2
    return 0


@kernel
def any_pair(geom: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether any contact (rows of ``geom``, geom ids) joins a geom of mask ``a`` with
    one of mask ``b`` (either order)."""
    for k in range(geom.shape[0]):
        g1, g2 = geom[k, 0], geom[k, 1]
        if (a[g1] and b[g2]) or (a[g2] and b[g1]):
            return True
    return False


class Layout(NamedTuple):
    """Byte offsets of ``ncon``, ``nefc``, ``contact``, ``efc_force`` in mjData (None: not
    verified), the size of mjContact and its fields' offsets (bytes)."""

    data: tuple[int, int, int, int] | None
    contact_size: int
    geom: int
    frame: int
    friction: int
    dim: int
    efc_address: int


_SCALARS = {"int": ctypes.c_int, "mjtNum": ctypes.c_double, "float": ctypes.c_float, "mjtSize": ctypes.c_int64,
            "size_t": ctypes.c_size_t, "uint64_t": ctypes.c_uint64, "uintptr_t": ctypes.c_size_t,
            "mjtBool": ctypes.c_ubyte, "mjtByte": ctypes.c_ubyte, "char": ctypes.c_char}


def _ctype(node, structs):
    from mujoco.introspect import ast_nodes

    if isinstance(node, ast_nodes.PointerType):
        return ctypes.c_void_p
    if isinstance(node, ast_nodes.ArrayType):
        return _ctype(node.inner_type, structs) * math.prod(node.extents)
    if isinstance(node, ast_nodes.ValueType):
        if node.name in _SCALARS:
            return _SCALARS[node.name]
        if node.name in structs:
            return _cstruct(node.name, structs)
    raise TypeError(f"no ctypes type for {node}")


@lru_cache(maxsize=None)
def _cstruct_cached(name: str):
    from mujoco.introspect import structs

    return _cstruct(name, structs.STRUCTS)


def _cstruct(name: str, structs):
    fields = [(f.name, _ctype(f.type, structs)) for f in structs[name].fields]
    return type(name, (ctypes.Structure,), {"_fields_": fields})


def _probe() -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A scene with contacts: a free sphere resting in a fixed one's surface."""
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><geom size='.1'/><geom size='.1' pos='.3 0 0'/>"
        "<body pos='0 0 .15'><freejoint/><geom size='.1'/></body></worldbody></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _read(address: int, ctype) -> int:
    return int(ctype.from_address(address).value or 0)


def _data_offsets(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int, int, int, int] | None:
    try:
        struct = _cstruct_cached("mjData")
        offsets = tuple(getattr(struct, name).offset for name in ("ncon", "nefc", "contact", "efc_force"))
    except (ImportError, KeyError, TypeError, AttributeError):
        return None
    for qpos in (data.qpos.copy(), np.r_[0.15, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0]):  # one contact, then two
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        if not (data.ncon and data.nefc):
            return None
        base = data._address
        ncon, nefc, contact, efc = offsets
        if (_read(base + ncon, ctypes.c_int) != data.ncon or _read(base + nefc, ctypes.c_int) != data.nefc
                or _read(base + contact, ctypes.c_void_p) != data.contact.dist.ctypes.data
                or _read(base + efc, ctypes.c_void_p) != data.efc_force.ctypes.data):
            return None
    return offsets


@lru_cache(maxsize=None)
def layout() -> Layout:
    """Where this MuJoCo keeps the fields (measured once per process, see the module docstring)."""
    model, data = _probe()
    contact = data.contact
    base = contact.dist.ctypes.data
    size = int(contact.geom.strides[0])
    fields = [int(getattr(contact, name).ctypes.data) - base for name in ("geom", "frame", "friction", "dim",
                                                                       "efc_address")]
    if size % 8 or fields[1] % 8 or fields[2] % 8 or fields[0] % 4 or fields[3] % 4 or fields[4] % 4:
        raise RuntimeError(f"mjContact's layout is not one the kernels can read: size {size}, offsets {fields}")
    return Layout(_data_offsets(model, data), size, *fields)


class DataTable:
    """The addresses of one MjData's contacts for `contact_rows` and `efc_forces`
    (``table``; ``fast``: in MjData itself, else in a shadow that `refresh` fills), and of
    its warning counts, qpos and qvel for `state_fine`."""

    def __init__(self, data: mujoco.MjData) -> None:
        lay = layout()
        self.data = data
        self.fast = lay.data is not None
        self.table = np.zeros(DATA_TABLE_SIZE, np.int64)
        t = self.table
        numbers, qpos, qvel = data.warning.number, data.qpos, data.qvel
        if numbers.strides[0] % 4 or not (qpos.flags.c_contiguous and qvel.flags.c_contiguous):
            raise RuntimeError("MjData's warning counts, qpos or qvel are not laid out as the kernels read them")
        t[C_WARNINGS], t[C_WARNING_STRIDE], t[C_NWARNING] = numbers.ctypes.data, numbers.strides[0] // 4, numbers.size
        t[C_QPOS], t[C_NQ], t[C_QVEL], t[C_NV] = qpos.ctypes.data, qpos.size, qvel.ctypes.data, qvel.size
        self._keep = (numbers, qpos, qvel)
        t[C_INTS], t[C_DOUBLES] = lay.contact_size // 4, lay.contact_size // 8
        t[C_GEOM], t[C_FRAME], t[C_FRICTION] = lay.geom // 4, lay.frame // 8, lay.friction // 8
        t[C_DIM], t[C_EFC_ADDRESS] = lay.dim // 4, lay.efc_address // 4
        if self.fast:
            base = data._address
            for slot, offset in zip((C_NCON, C_NEFC, C_CONTACT, C_EFC_FORCE), lay.data):
                t[slot] = base + offset
        else:
            self._counts = np.zeros(2, np.int32)
            self._pointers = np.zeros(2, np.int64)
            t[C_NCON], t[C_NEFC] = self._counts.ctypes.data, self._counts.ctypes.data + 4
            t[C_CONTACT], t[C_EFC_FORCE] = self._pointers.ctypes.data, self._pointers.ctypes.data + 8

    def refresh(self) -> None:
        """Copy the four values into the shadow (no-op when ``fast``): before a kernel
        reads the table, after every MuJoCo call that changes the contacts."""
        if self.fast:
            return
        data = self.data
        ncon, nefc = data.ncon, data.nefc
        self._counts[:] = ncon, nefc
        self._pointers[:] = (data.contact.dist.ctypes.data if ncon else 0,
                             data.efc_force.ctypes.data if nefc else 0)
