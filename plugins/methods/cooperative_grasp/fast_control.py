"""The force controller's compiled cycle: ch4_kernel.c's arithmetic and ch4_smoother.cpp's ruckig step, via ctypes.

:class:`ControlKernel` binds one :class:`~.controller.ForceController` to
the libraries :mod:`.fast_kernel` builds and loads: the tare, the filter,
Alg. 1/2 and the target's bounds in C (``softlab_ch4_control``), and, where
the smoother library is built, ruckig's jerk-limited step and the norm clip
in the same call (``softlab_ch4_control_smoothed``). Both are the
reference's operations in its order, bit for bit
(tests/ch4/test_fast_kernel.py).
"""

from __future__ import annotations

import math

from softlab.errors import DeviceFault, SoftlabError

from .fast_kernel import ENV

_ZERO6 = (0.0,) * 6
_ndarray = None  # numpy's ndarray, bound when the first ControlKernel is made (no numpy import at module load)

# the controller's vector K (offsets: the K_* #defines of ch4_kernel.c)
K_IN, K_OUT, K_BIAS, K_N, K_CONST, K_VERTS = 0, 18, 58, 78, 81, 111
K_V = 6  # the smoother's velocity (the twist) and acceleration, K[6:18]


class ControlKernel:
    """A :class:`~.controller.ForceController`'s cycle through the compiled arithmetic and, where the smoother
    library is built, the compiled ruckig step too (one C call a cycle); else ruckig's step stays in Python.

    The filter's state lives in the kernel's vector (the controller's
    ``reset`` and ``tare`` set ``_kstale`` and the next cycle copies the tare
    and the restart in). With the compiled smoother, the smoother's velocity
    and acceleration live there too and ruckig's input in the smoother
    (``reset`` and ``_halt`` set ``_sstale``); the controller's ``_v``, ``_a``
    and ``_inp`` are then the reference path's only. Without it, the
    smoother's velocity and acceleration go in every cycle, the filtered
    wrench, e_c, ξ_d, the bounded target and the axis limits come out.
    """

    def __init__(self, ctrl, lib, smoother_lib=None):
        import ctypes
        import struct
        import weakref

        import numpy as np

        from .algorithms import TANGENTIAL_EPS

        global _ndarray
        _ndarray = np.ndarray
        if lib.softlab_ch4_control_layout() != K_VERTS:
            raise SoftlabError("the ch. 4 kernel's controller layout does not match fast_kernel.py",
                               hint=f"set {ENV}=reference, and report it")
        self.c = ctrl
        verts = [float(v) for xy in ctrl._verts for v in xy]
        K = (ctypes.c_double * (K_VERTS + len(verts)))()
        K[K_CONST:] = (ctrl.dt, ctrl._gf, ctrl._gfr, ctrl._gm, ctrl._gmr, ctrl._f_min, ctrl._f_max,
                       float(ctrl._mu_s), float(ctrl._mu_t), float(ctrl._k_mb), *(float(g) for g in ctrl._ginv),
                       1.0 if ctrl._ep else 0.0, ctrl._k_f, ctrl._k_m, ctrl._vaim, ctrl._waim, ctrl._amax, ctrl._jmax,
                       ctrl._aamax, ctrl._jjmax, float(TANGENTIAL_EPS), float(len(ctrl._verts)), *verts)
        self.K = K
        self._in = struct.Struct("18d").pack_into
        self._w_in = struct.Struct("6d").pack_into
        self._out = struct.Struct("40d").unpack_from
        self._fused_out = struct.Struct("52d").unpack_from
        self._state = struct.Struct("20d").pack_into
        self._normal = struct.Struct("3d").pack_into
        self._control = lib.softlab_ch4_control
        self._normal_in = None
        self.sm = None
        if smoother_lib is not None:
            c6 = (ctypes.c_double * 7)(ctrl.dt, ctrl._amax, ctrl._aamax, ctrl._jmax, ctrl._jjmax, ctrl._vmax,
                                       ctrl._wmax)
            handle = smoother_lib.softlab_ch4_smoother_new(c6)
            if not handle:
                raise SoftlabError("the ch. 4 smoother could not be created", hint=f"set {ENV}=reference")
            self.sm = ctypes.c_void_p(handle)
            self._sm_lib = smoother_lib
            weakref.finalize(self, smoother_lib.softlab_ch4_smoother_free, handle)
            fused = lib.softlab_ch4_control_smoothed
            fused.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
            fused.restype = ctypes.c_int
            fn = ctypes.cast(smoother_lib.softlab_ch4_smooth, ctypes.c_void_p)
            self._fused = fused
            self._fused_args = (ctypes.addressof(K), self.sm, fn)

    def push(self) -> None:
        """The controller's tare, sign and filter state into the vector (after ``reset`` or ``tare``)."""
        c = self.c
        self._state(self.K, K_BIAS * 8, *c._bias, c._sign, 1.0 if c._started else 0.0, *c._x, *c._xd)
        c._kstale = False

    def push_smoother(self) -> None:
        """The reference smoother's state into the compiled one (after ``reset``: all of ruckig's input; after
        ``_halt``: its velocity and acceleration, zero)."""
        import ctypes

        c = self.c
        D6 = ctypes.c_double * 6
        pos = D6(*c._inp.current_position) if c._sstale == 2 else None
        self._sm_lib.softlab_ch4_smoother_set(self.sm, pos, D6(*c._v), D6(*c._a))
        self._in(self.K, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *c._v, *c._a)
        c._sstale = 0

    def smoother_state(self) -> tuple[list, list, list]:
        """ruckig's current position, velocity and acceleration in the compiled smoother (for tests)."""
        import ctypes

        out = [(ctypes.c_double * 6)() for _ in range(3)]
        self._sm_lib.softlab_ch4_smoother_get(self.sm, *out)
        return tuple(list(a) for a in out)

    def step_floats(self, raw_wrench, normal, stamp: float | None = None) -> tuple:
        """``ForceController.step_floats`` with the compiled smoother: the reference's stamp check and wrench
        conversion, then :meth:`step` (the controller binds it in place of its own, one call less a cycle)."""
        c = self.c
        if c._faulted:
            return _ZERO6
        if stamp is not None:
            last = c._last_stamp
            if last is not None and stamp <= last:
                c._same += 1
                if c._same >= c._stale_cycles:
                    c._faulted = True
                    c._halt()
                    c.last.fault = "stale"
                    raise DeviceFault(
                        f"F/T data stale: timestamp {stamp!r} has not advanced for {c._same} cycles",
                        device="ft",
                        kind="stale",
                    )
            else:
                c._same = 0
                c._last_stamp = stamp
        w = raw_wrench.tolist() if type(raw_wrench) is _ndarray and raw_wrench.ndim == 1 else raw_wrench
        return self.step(float(w[0]), float(w[1]), float(w[2]), float(w[3]), float(w[4]), float(w[5]), normal)

    def step(self, w0: float, w1: float, w2: float, w3: float, w4: float, w5: float, normal) -> tuple:
        """``ForceController.step_floats`` after the stamp check and the wrench's conversion to floats."""
        c, K = self.c, self.K
        if c._kstale:
            self.push()
        bad_normal = False
        if not (type(normal) is tuple and normal is self._normal_in):
            nx, ny, nz = float(normal[0]), float(normal[1]), float(normal[2])
            nn = math.sqrt(nx * nx + ny * ny + nz * nz)
            if nn > 1e-12:
                nx, ny, nz = nx / nn, ny / nn, nz / nn
                self._normal_in, c._normal_unit = normal, (nx, ny, nz)
                self._normal(K, K_N * 8, nx, ny, nz)
            else:
                bad_normal = True  # raised below, after the wrench's own check (the reference's order)
        if self.sm is not None:
            if c._sstale:
                self.push_smoother()
            self._w_in(K, 0, w0, w1, w2, w3, w4, w5)
            # a bad normal faults before the smoothing (the reference's order): the arithmetic alone
            r = self._control(K) if bad_normal else self._fused(*self._fused_args)
        else:
            self._in(K, 0, w0, w1, w2, w3, w4, w5, *c._v, *c._a)
            r = self._control(K)
        if r & 1:
            sign, b = c._sign, c._bias
            z = [sign * (w0 - b[0]), sign * (w1 - b[1]), sign * (w2 - b[2]),
                 sign * (w3 - b[3]), sign * (w4 - b[4]), sign * (w5 - b[5])]
            c._faulted = True
            c._halt()
            c.last.fault = "wrench"
            raise DeviceFault(f"F/T sample is not finite: {z}", device="ft", kind="fault")
        if bad_normal:
            c._faulted = True
            c._halt()
            c.last.fault = "normal"
            raise DeviceFault("contact normal is zero or not finite", device="normal", kind="fault")
        last = c.last
        if self.sm is not None:
            T = self._fused_out(K, K_V * 8)
            if r:
                c.fallback_count += (r >> 1) & 1
                c.clip_count += (r >> 2) & 1
            twist = T[0:6]
            last._wrench, last._e_c, last._xi_d, last._twist = T[12:18], T[18:24], T[24:30], twist
            last.p_min, last.f_n, last.f_t, last.m_n = T[51], T[48], T[49], T[50]
            return twist
        T = self._out(K, K_OUT * 8)
        twist = tuple(c._otg_step(list(T[18:24]), list(T[24:30]), list(T[30:36])))
        last._wrench, last._e_c, last._xi_d, last._twist = T[0:6], T[6:12], T[12:18], twist
        last.p_min, last.f_n, last.f_t, last.m_n = T[39], T[36], T[37], T[38]
        return twist
