"""Pure control and estimation maths for mavfc (PX4's ``src/lib``, ArduPilot's ``AC_*`` libraries).

Why a separate package: everything here is a deterministic function of its arguments and its own
state. Nothing in :mod:`mavfc.lib` touches the bus, the parameters, the clock or the hardware, so
each class can be unit-tested in isolation (``tests/lib``) and reused by the simulator.

Shape of every class: setters for gains and limits, ``update(state..., dt) -> output``, and
``reset()`` / ``reset_integral()``. Time always comes in as an argument (``dt`` or ``t_s``); no
wall-clock reads, so lockstep SITL stays deterministic.

Why plain floats and tuples, never numpy: this is the inner loop. numpy costs a fixed 1-5 us per
small operation, which is 5-10x slower than unrolled float arithmetic on 3-vectors and
quaternions (docs: perf-anchors A7-A11). Targets are a few microseconds per call; each module
states its measured cost in its docstring.

Frames (see :mod:`mavfc.frames`): world NED, body FRD, Hamilton quaternions ``(w, x, y, z)``
rotating body -> world, Euler angles ZYX ``(roll, pitch, yaw)``. Positive roll = right side down,
positive pitch = nose up, positive yaw = nose right (clockwise seen from above).
"""
