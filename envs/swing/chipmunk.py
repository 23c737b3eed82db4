"""Chipmunk's C functions and C structs for the swing's bodies, through pymunk's cffi binding.

``_Chipmunk`` gives a ``SwingWorld`` its step, getters and setters either as pymunk's C functions
(``pymunk.cp``) or, where pymunk's internals are not as expected (or with ``direct=False``), as
pymunk's public API: the same numbers bit for bit. The ``_CP_*`` offsets say where Chipmunk 7
keeps a body's fields inside its ``struct cpBody``; they are used only once checked, body by
body. ``envs/SWING.md`` (Simulation speed) says why this layer exists and what it saves.
"""

from __future__ import annotations

import math

import pymunk

# A body's record in ``_Chipmunk.read()``'s flat list (pymunk.batch's packing of these fields).
_ANGLE, _X, _Y, _VX, _VY, _W = range(6)
_STRIDE = 6
# Where Chipmunk 7 keeps a body's fields, counted in cpFloats (doubles) from the start of its
# ``struct cpBody`` (chipmunk_structs.h: velocity_func, position_func, m, m_inv, i, i_inv, cog,
# p, v, f, a, w, t, transform, ...). ``_Chipmunk`` checks these against the C getters and
# setters of every body before it uses them.
_CP_MASS, _CP_MOMENT = 2, 4
_CP_X, _CP_Y = 8, 9  # the position: a SwingWorld's bodies have their centre of gravity there
_CP_VX, _CP_VY, _CP_FX, _CP_FY, _CP_ANGLE, _CP_W, _CP_TORQUE = 10, 11, 12, 13, 14, 15, 16
_CP_FIELDS = 17  # the cpFloats a view covers: up to the torque


class _Chipmunk:
    """Chipmunk's C functions for the bodies of one space, called through pymunk's cffi binding.

    ``step(space, dt)``, the getters and setters (``get_angle``, ``set_torque``, ...,
    ``set_phase`` and ``set_anchor_a`` for a joint's ``constraint(joint)`` handle) take the
    ``space`` and ``handles`` here. With ``direct`` (pymunk's internals as in 7.4) they are
    Chipmunk's C functions; otherwise, or with ``direct=False``, pymunk's public API: the same
    numbers bit for bit. ``cpSpaceStep`` is all that ``Space.step`` runs for a space without
    shapes, collision handlers or callbacks, as a ``SwingWorld``'s is.

    ``read()`` gives every body's state as a flat list of ``[angle, x, y, vx, vy, w]`` per body
    (``_STRIDE`` floats, at ``_ANGLE``, ..., ``_W``), in the order the bodies were added: in one
    C call (pymunk's batch iterator) where ``batched``. ``read_velocities()``: ``vx, vy, w`` of
    every body, one flat list.

    ``fields``: per body, a ``memoryview`` of doubles over the start of its C struct (indexed by
    the ``_CP_*`` offsets), or None. Reading and writing them is what the C getters and setters
    do (``cpBodySet*`` also wakes the body, which means nothing with sleeping off, as a
    ``SwingWorld`` has it). The views are made only with ``struct_access``, and only if every
    body's fields read and write as the getters and setters say; they live as long as this
    object, which keeps the bodies alive. ``compiled``: the compiled loop (``envs.swing.loop``)
    may run on these bodies, which needs the checked ``fields``.
    """

    def __init__(
        self,
        space: pymunk.Space,
        bodies: list[pymunk.Body],
        direct: bool = True,
        struct_access: bool = True,
        compiled: bool = True,
    ):
        self.bodies = bodies
        try:
            if not direct:
                raise AttributeError("direct=False")
            lib = pymunk.cp
            self.space = space._space
            self.handles = [body._body for body in bodies]
            self.step = lib.cpSpaceStep
            self.get_angle = lib.cpBodyGetAngle
            self.get_velocity = lib.cpBodyGetVelocity
            self.get_angular_velocity = lib.cpBodyGetAngularVelocity
            self.set_force = lib.cpBodySetForce
            self.set_torque = lib.cpBodySetTorque
            self.local_to_world = lib.cpBodyLocalToWorld
            self.world_to_local = lib.cpBodyWorldToLocal
            # What GearJoint.phase and PivotJoint.anchor_a's setters call.
            self.set_phase = lib.cpGearJointSetPhase
            self.set_anchor_a = lib.cpPivotJointSetAnchorA
            self.direct = True
        except AttributeError:
            self.direct = False
            self.space = space
            self.handles = list(bodies)
            self.step = pymunk.Space.step
            self.get_angle = lambda body: body.angle
            self.get_velocity = lambda body: body.velocity
            self.get_angular_velocity = lambda body: body.angular_velocity
            self.set_force = lambda body, force: setattr(body, "force", force)
            self.set_torque = lambda body, torque: setattr(body, "torque", torque)
            self.local_to_world = lambda body, point: body.local_to_world(point)
            self.world_to_local = lambda body, point: body.world_to_local(point)
            self.set_phase = lambda joint, phase: setattr(joint, "phase", phase)
            self.set_anchor_a = lambda joint, anchor: setattr(joint, "anchor_a", anchor)
        self.read = self._read_each
        self.batched = False
        try:
            batched = self._batched_reader(space) if self.direct else None
        except (AttributeError, ImportError, KeyError, TypeError):
            batched = None
        # Only if it reads the same numbers as the bodies' own properties, in the same order.
        if batched is not None and batched() == self._read_each():
            self.read = batched
            self.batched = True
        self.fields: list[memoryview] | None = None
        if self.direct and struct_access:
            try:
                self.fields = self._struct_views()
            except (AttributeError, TypeError, ValueError, pymunk.ffi.error):
                self.fields = None
        if self.fields is None:
            self.read_velocities = self._read_velocities
        else:
            fields = self.fields
            self.read_velocities = lambda: [
                x for f in fields for x in (f[_CP_VX], f[_CP_VY], f[_CP_W])
            ]
        # The compiled loop writes the structs too: only where their fields were checked.
        self.compiled = compiled and self.fields is not None

    def constraint(self, joint: pymunk.Constraint):
        """The handle that ``set_phase`` and ``set_anchor_a`` take for ``joint``."""
        return joint._constraint if self.direct else joint

    def _read_velocities(self) -> list[float]:
        """``vx, vy, w`` of every body in one flat list (with ``fields``, straight from the
        structs)."""
        state = self.read()
        return [state[i + f] for i in range(0, len(state), _STRIDE) for f in (_VX, _VY, _W)]

    def _struct_views(self) -> list[memoryview] | None:
        """Views of the bodies' C structs, or None unless Chipmunk's fields lie where
        ``_CP_*`` says for every body (checked through the C getters and setters, which leave
        each body as it was)."""
        lib, ffi = pymunk.cp, pymunk.ffi
        if ffi.typeof("cpFloat") is not ffi.typeof("double"):
            return None
        size = ffi.sizeof("double")
        views = []
        for handle in self.handles:
            view = memoryview(ffi.buffer(ffi.cast("double *", handle), _CP_FIELDS * size))
            view = view.cast("d")
            if not self._fields_match(lib, handle, view):
                return None
            views.append(view)
        return views

    @staticmethod
    def _fields_match(lib, handle, view: memoryview) -> bool:
        v, w = lib.cpBodyGetVelocity(handle), lib.cpBodyGetAngularVelocity(handle)
        f, t = lib.cpBodyGetForce(handle), lib.cpBodyGetTorque(handle)
        velocity, force = (v.x, v.y), (f.x, f.y)
        probe = (0.5**0.5, -(3.0**0.5), math.pi, -math.e)  # distinct, none 0 or 1
        try:
            # Read: the setters' values must show up in the view, next to mass, moment, angle.
            lib.cpBodySetVelocity(handle, probe[:2])
            lib.cpBodySetAngularVelocity(handle, probe[2])
            known = (
                lib.cpBodyGetMass(handle),
                lib.cpBodyGetMoment(handle),
                lib.cpBodyGetAngle(handle),
            )
            if (view[_CP_VX], view[_CP_VY], view[_CP_W]) != probe[:3] or (
                view[_CP_MASS],
                view[_CP_MOMENT],
                view[_CP_ANGLE],
            ) != known:
                return False
            # Write (only now that the layout is confirmed): the getters must see it.
            view[_CP_FX], view[_CP_FY], view[_CP_TORQUE] = probe[3], probe[0], probe[1]
            f = lib.cpBodyGetForce(handle)
            return (f.x, f.y, lib.cpBodyGetTorque(handle)) == (probe[3], probe[0], probe[1])
        finally:
            lib.cpBodySetVelocity(handle, velocity)
            lib.cpBodySetAngularVelocity(handle, w)
            lib.cpBodySetForce(handle, force)
            lib.cpBodySetTorque(handle, t)

    def _read_each(self) -> list[float]:
        out: list[float] = []
        for body in self.bodies:
            vx, vy = body.velocity
            x, y = body.position
            out += (body.angle, x, y, vx, vy, body.angular_velocity)
        return out

    def _batched_reader(self, space: pymunk.Space):
        from pymunk import batch

        fields = (
            batch.BodyFields.ANGLE
            | batch.BodyFields.POSITION
            | batch.BodyFields.VELOCITY
            | batch.BodyFields.ANGULAR_VELOCITY
        )
        layout = batch.get_body_layout(fields)
        packing = (
            layout.float_stride,
            layout[batch.BodyFields.ANGLE][0],
            layout[batch.BodyFields.POSITION][0],
            layout[batch.BodyFields.VELOCITY][0],
            layout[batch.BodyFields.ANGULAR_VELOCITY][0],
        )
        if packing != (_STRIDE, _ANGLE, _X, _VX, _W):
            return None
        lib, ffi = pymunk.cp, pymunk.ffi
        n = _STRIDE * len(self.bodies)
        # The iterator also visits the space's static body, after the dynamic ones.
        floats = ffi.gc(lib.pmFloatArrayNew(n + _STRIDE), lib.pmFloatArrayFree)
        ints = ffi.gc(lib.pmIntArrayNew(0), lib.pmIntArrayFree)
        data = ffi.new("pmBatchedData *")
        data.fields = fields.value
        data.floatArray = floats
        data.intArray = ints
        self._batch_buffers = (floats, ints, data)  # kept alive with the reader
        iterator = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        each, unpack, handle = lib.cpSpaceEachBody, ffi.unpack, space._space

        def read() -> list[float]:
            floats.num = 0
            each(handle, iterator, data)
            return unpack(floats.arr, min(n, floats.num))

        return read
