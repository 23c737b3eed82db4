"""The swing's physics loop compiled with numba: ``SwingWorld.advance`` without Python per step.

``run_steps`` is ``SwingWorld._run_python`` statement for statement, compiled to a C function
that writes the drag into the bodies' C structs, calls ``cpSpaceStep`` and reads the rod's
angular velocity back: the same seed gives the same numbers bit for bit (``tests/test_swing.py``
compares the paths). After the last step it also writes every body's state and the total energy,
as ``SwingWorld.read_state`` and ``energy`` give them (``SwingWorld.advance_read``).

A twin kept for speed: the reference is ``envs.swing.world``'s Python loop on pymunk's public API
(``SwingWorld.direct_chipmunk = False``); ``tests/test_swing.py``
(``test_struct_access_gives_the_c_calls_and_public_apis_numbers``) holds every path equal to it.

Every C address and the struct offsets (``envs.swing.chipmunk``) come in at run time, so the
compiled code is cached on disk (``cache=True``); ``Loop`` calls it through cffi. How it reaches
Chipmunk, and what it saves: ``envs/SWING.md``, Simulation speed. ``envs.swing.world`` imports
this module only when a world is built, and runs the Python loop where numba will not load.
"""

from __future__ import annotations

import math

import numba
import pymunk
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

# Where Chipmunk 7 keeps a body's fields (checked for every body before this loop is used).
# They are passed in at run time, not compiled in: numba's disk cache only notices changes to
# this file, so a compiled-in copy of chipmunk.py's numbers could go stale there.
import envs.swing.chipmunk as chipmunk

# ``run_steps``'s two arrays. ``addresses`` (uint64): cpSpaceStep, the space, the rod, the torso,
# the field offsets (``_FIELDS``), then every body in SwingWorld's order. ``io`` (double), with
# n bodies: the inputs (below, then per body its energy terms: half mass, half moment, weight),
# then the outputs: per body the (vx, vy, w) before the last step, per body the state after it
# as ``SwingWorld.read_state`` gives it (angle, x, y, vx, vy, w), the energy, and the
# turning-point candidates as (time, angle) pairs.
_FIELDS = ("ANGLE", "X", "Y", "VX", "VY", "FX", "FY", "W", "TORQUE")  # chipmunk._CP_<name>
_STEP, _SPACE, _ROD, _TORSO = range(4)
_ANGLE, _X, _Y, _VX, _VY, _FX, _FY, _W, _TORQUE = range(4, 4 + len(_FIELDS))
_BODIES = 4 + len(_FIELDS)
_DT, _LAST_W, _DRAG, _MINUS_ROD_DRAG, _MINUS_ROBOT_DRAG, _TERMS = range(6)


def _offsets(n_bodies: int) -> tuple[int, int, int, int]:
    """Where ``io``'s velocities, state, energy and candidates start, for ``n_bodies``."""
    velocities = _TERMS + 3 * n_bodies
    state = velocities + 3 * n_bodies
    energy = state + 6 * n_bodies
    return velocities, state, energy, energy + 1


_compiled_offsets = numba.njit(cache=True)(_offsets)


@intrinsic
def _space_step(typingctx, step_address, space_address, dt):
    """``cpSpaceStep(space, dt)``, both pointers given as integers."""

    def codegen(context, builder, signature, args):
        step, space, delta = args
        pointer = ir.IntType(8).as_pointer()
        function = ir.FunctionType(ir.VoidType(), [pointer, ir.DoubleType()])
        builder.call(
            builder.inttoptr(step, function.as_pointer()),
            [builder.inttoptr(space, pointer), delta],
        )
        return context.get_dummy_value()

    return types.void(types.uint64, types.uint64, types.float64), codegen


@intrinsic
def _doubles(typingctx, address):
    """The integer ``address`` as a pointer to doubles."""

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())

    return types.CPointer(types.float64)(types.uint64), codegen


_SIGNATURE = types.int64(
    types.CPointer(types.uint64),
    types.CPointer(types.float64),
    types.int64,
    types.int64,
    types.int64,
)


@numba.cfunc(_SIGNATURE, cache=True)
def run_steps(addresses, io, n_bodies, first, last):
    """Physics steps ``first`` to ``last`` (counted from 1), as ``SwingWorld._run_python``
    runs them. Returns how many turning-point candidates it wrote into ``io``."""
    step, space, dt = addresses[_STEP], addresses[_SPACE], io[_DT]
    angle_at, x_at, y_at = addresses[_ANGLE], addresses[_X], addresses[_Y]
    vx_at, vy_at, fx_at, fy_at = addresses[_VX], addresses[_VY], addresses[_FX], addresses[_FY]
    w_at, torque_at = addresses[_W], addresses[_TORQUE]
    rod, torso = _doubles(addresses[_ROD]), _doubles(addresses[_TORSO])
    drag, minus_rod_drag, minus_robot_drag = (
        io[_DRAG] != 0.0,
        io[_MINUS_ROD_DRAG],
        io[_MINUS_ROBOT_DRAG],
    )
    velocities, state, energy, candidates = _compiled_offsets(n_bodies)
    last_w = io[_LAST_W]
    found = 0
    for n in range(first, last + 1):
        if n == last:
            for i in range(n_bodies):
                body = _doubles(addresses[_BODIES + i])
                io[velocities + 3 * i] = body[vx_at]
                io[velocities + 3 * i + 1] = body[vy_at]
                io[velocities + 3 * i + 2] = body[w_at]
        if drag:
            # Chipmunk clears forces after each step, so they are set anew every step.
            rod[torque_at] = minus_rod_drag * last_w * abs(last_w)
            vx = torso[vx_at]
            vy = torso[vy_at]
            k = minus_robot_drag * math.sqrt(vx * vx + vy * vy)
            torso[fx_at] = k * vx
            torso[fy_at] = k * vy
        _space_step(step, space, dt)
        w = rod[w_at]
        if (w > 0.0) != (last_w > 0.0) and last_w != 0.0:
            io[candidates + 2 * found] = n * dt
            io[candidates + 2 * found + 1] = rod[angle_at]
            found += 1
        last_w = w
    io[_LAST_W] = last_w
    # The state after the last step, and SwingWorld.energy's sum over it, term for term.
    total = 0.0
    for i in range(n_bodies):
        body = _doubles(addresses[_BODIES + i])
        at = state + 6 * i
        io[at] = body[angle_at]
        io[at + 1] = body[x_at]
        io[at + 2] = body[y_at]
        io[at + 3] = body[vx_at]
        io[at + 4] = body[vy_at]
        io[at + 5] = body[w_at]
        term, before = _TERMS + 3 * i, velocities + 3 * i
        v2 = io[before] * body[vx_at] + io[before + 1] * body[vy_at]
        total += (
            io[term] * v2 + io[term + 1] * (io[before + 2] * body[w_at]) + io[term + 2] * body[y_at]
        )
    io[energy] = total
    return found


class Loop:
    """``run_steps`` bound to one world's space and bodies (cffi pointers) and their energy
    terms ``(half mass, half moment, weight)``. ``loop(first, last, last_w)`` runs the steps and
    returns what ``SwingWorld._run_python`` leaves behind: the rod's last angular velocity,
    every body's (vx, vy) and w before the last step as one flat list, and the candidates;
    ``state_and_energy()`` then gives what ``SwingWorld.read_state`` and ``energy`` would."""

    def __init__(
        self,
        space,
        rod,
        torso,
        bodies: list,
        terms: list[tuple[float, float, float]],
        dt: float,
        rod_drag: float,
        robot_drag: float,
    ):
        ffi = pymunk.ffi
        self._unpack, self._new = ffi.unpack, ffi.new
        self._run = ffi.cast(
            "int64_t (*)(uint64_t *, double *, int64_t, int64_t, int64_t)", run_steps.address
        )
        pointers = (ffi.addressof(pymunk.cp, "cpSpaceStep"), space, rod, torso)
        fields = [getattr(chipmunk, f"_CP_{name}") for name in _FIELDS]
        bodies_at = [int(ffi.cast("uintptr_t", p)) for p in bodies]
        self._addresses = ffi.new(
            "uint64_t[]", [int(ffi.cast("uintptr_t", p)) for p in pointers] + fields + bodies_at
        )
        self._n = n = len(bodies)
        inputs = [0.0] * _TERMS
        inputs[_DT] = dt
        inputs[_DRAG] = 1.0 if rod_drag > 0.0 or robot_drag > 0.0 else 0.0
        inputs[_MINUS_ROD_DRAG] = -rod_drag
        inputs[_MINUS_ROBOT_DRAG] = -robot_drag
        self._inputs = inputs + [x for term in terms for x in term]
        self._velocities, self._state, self._energy, self._candidates = _offsets(n)
        self._io = self._allocate(64)

    def _allocate(self, candidates: int):
        return self._new(
            "double[]",
            self._inputs + [0.0] * (self._candidates - len(self._inputs) + 2 * candidates),
        )

    def __call__(
        self, first: int, last: int, last_w: float
    ) -> tuple[float, list[float], list[tuple[float, float]]]:
        io, n = self._io, self._n
        if len(io) < self._candidates + 2 * (last - first + 1):  # room for a candidate a step
            io = self._io = self._allocate(last - first + 1)
        io[_LAST_W] = last_w
        found = self._run(self._addresses, io, n, first, last)
        velocities = self._unpack(io + self._velocities, 3 * n)
        if not found:
            return io[_LAST_W], velocities, []
        c = self._unpack(io + self._candidates, 2 * found)
        return io[_LAST_W], velocities, list(zip(c[0::2], c[1::2], strict=True))

    def state_and_energy(self) -> tuple[list[float], float]:
        """After a call: the state as ``SwingWorld.read_state`` gives it, and its energy."""
        io = self._io
        return self._unpack(io + self._state, 6 * self._n), io[self._energy]
