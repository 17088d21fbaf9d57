"""The ch. 4 compiled kernels: ch4_kernel.c and ch4_smoother.cpp, built on first use into softlab's cache, via ctypes.

The pure-Python world (:mod:`.world`), operator hand (:mod:`.operator`) and
controller (:mod:`.controller`, ruckig through its wheel) are the readable
reference; the compiled files are their transcription, operation for
operation, compiled without ``-ffast-math`` and with ``-ffp-contract=off``
so that they give the same doubles bit for bit (tests/ch4/test_fast_kernel.py):

- ch4_kernel.c (C): the world's substep with the virtual operator's hand
  impedance, and the controller's arithmetic (tare, filter, Alg. 1/2,
  target bounds, axis limits); a quick build;
- ch4_kernel.c also runs many whole control cycles of a trial in one call
  (``softlab_ch4_cycles``: the sim F/T, the controller, the guards'
  predicates, the world; :mod:`.batch`);
- ch4_smoother.cpp (C++) with ruckig's own sources (vendor/ruckig, the
  version of the wheel the reference calls): the controller's jerk-limited
  step and norm clip, called from the C kernel through a pointer; a longer
  build, once (benchmarks/bench_ch4_trial.py prints both build times).

Why ctypes over C files rather than numba or an extension built at install
time: no new dependency and no import cost on the CLI's start-up path (this
module is imported by the world, when a simulation starts), one build per
source version (cached under ``softlab.plugin_cache.cache_dir()/kernels``,
keyed by the sources' hash), and an editable install needs no rebuild step.
:class:`Compiled` binds a simulator (here); :class:`.fast_control.ControlKernel`
a controller.

``SOFTLAB_CH4_KERNEL`` selects the kernel: ``auto`` (the default: the compiled
kernels where the compilers build them, else the reference; the controller's
arithmetic compiled with ruckig through its wheel where only a C compiler
is there), ``fast`` (both compiled, or an error saying why not) or
``reference`` (pure Python).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

from softlab.errors import SoftlabError

SOURCE = Path(__file__).with_name("ch4_kernel.c")
ENV = "SOFTLAB_CH4_KERNEL"
CHOICES = ("auto", "fast", "reference")
FLAGS = ("-O2", "-fPIC", "-shared", "-fno-fast-math", "-ffp-contract=off")

# the state vector S and the parameter vector P (offsets: the #defines of ch4_kernel.c)
S_XB, S_VB, S_WB, S_QB, S_RB = 0, 3, 6, 9, 13
S_XP, S_VP, S_WP, S_QP, S_RP = 22, 25, 28, 31, 35
S_Z, S_SLIP, S_T, S_NF, S_CA, S_WR, S_CF = 44, 47, 48, 49, 50, 51, 57
S_CMD = 69  # inputs: the commanded twist (6), the hand's wrench (6), a hand flag, h
N_STATE, N_PARAM = 83, 33
N_OP = 55  # the virtual operator's impedance parameters (the O_* #defines)

_lib = None
_why_not = ""


def choice() -> str:
    """The kernel ``SOFTLAB_CH4_KERNEL`` asks for (checked: a bad value is an error, not a silent default)."""
    value = os.environ.get(ENV, "auto").strip().lower() or "auto"
    if value not in CHOICES:
        raise SoftlabError(f"{ENV}={value!r} is not a kernel", hint=f"use one of {', '.join(CHOICES)}")
    return value


def _compiler() -> str | None:
    for name in (os.environ.get("CC", ""), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def library_path() -> Path:
    """Where the built kernel lives: softlab's cache, one file per source version and machine."""
    from softlab.plugin_cache import cache_dir

    key = hashlib.sha256(SOURCE.read_bytes() + " ".join(FLAGS).encode() + platform.machine().encode()).hexdigest()[:16]
    return cache_dir() / "kernels" / f"ch4_kernel-{key}.so"


def build() -> Path:
    """Compile ch4_kernel.c into the cache (atomically: concurrent trials may build it at once); its path."""
    if not SOURCE.is_file():
        raise SoftlabError(f"the C kernel's source {SOURCE.name} is missing from this install",
                           hint=f"reinstall softlab, or set {ENV}=reference")
    out = library_path()
    if out.is_file():
        return out
    cc = _compiler()
    if cc is None:
        raise SoftlabError("no C compiler (cc, gcc or clang) to build the ch. 4 kernel",
                           hint=f"install one, or set {ENV}=reference")
    return _compile(out, [cc, *FLAGS, "-o", "{out}", str(SOURCE), "-lm"], cc)


def _compile(out: Path, argv: list[str], cc: str, what: str = "the ch. 4 kernel") -> Path:
    """Run ``argv`` (its "{out}" a temporary file beside ``out``), then move the result to ``out`` atomically."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
    except OSError as exc:
        raise SoftlabError(f"cannot write {what} into {out.parent}: {exc.strerror or exc}",
                           hint=f"set SOFTLAB_CACHE_DIR to a writable folder, or {ENV}=reference") from None
    os.close(fd)
    try:
        try:
            proc = subprocess.run([tmp if a == "{out}" else a for a in argv], capture_output=True, text=True,
                                  timeout=300)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise SoftlabError(f"building {what} with {cc} failed: {exc}",
                               hint=f"set {ENV}=reference to run the pure-Python kernel") from None
        if proc.returncode != 0:
            first = (proc.stderr.strip().splitlines() or ["(no message)"])[0]
            raise SoftlabError(f"building {what} with {cc} failed: {first}",
                               hint=f"set {ENV}=reference to run the pure-Python kernel")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


def load():
    """The loaded C kernel (built if needed); raises SoftlabError when it cannot be."""
    global _lib
    if _lib is None:
        try:
            lib = ctypes.CDLL(str(build()))
        except OSError as exc:
            raise SoftlabError(f"loading the ch. 4 kernel failed: {exc}",
                               hint=f"set {ENV}=reference to run the pure-Python kernel") from None
        if lib.softlab_ch4_layout() != N_STATE * 1000 + N_PARAM:
            raise SoftlabError("the ch. 4 kernel's state layout does not match fast_kernel.py",
                               hint=f"set {ENV}=reference, and report it")
        lib.softlab_ch4_substep.restype = None
        _lib = lib
    return _lib


def kernel():
    """The C kernel the environment asks for, or None for the reference (``auto`` without a compiler)."""
    global _why_not
    want = choice()
    if want == "reference":
        return None
    if want == "fast":
        return load()
    try:
        return load()
    except SoftlabError as exc:
        _why_not = exc.message
        return None


def why_not() -> str:
    """Why ``auto`` fell back to the reference kernel ("" when it did not)."""
    return _why_not


# -- the controller's smoother: ruckig's C++ (vendor/ruckig) and ch4_smoother.cpp, one library --------------
SMOOTHER = Path(__file__).with_name("ch4_smoother.cpp")
VENDOR = Path(__file__).with_name("vendor") / "ruckig"
RUCKIG_VERSION = "0.19.4"  # the vendored sources' version: the reference path's wheel must be the same
CXXFLAGS = (*FLAGS, "-std=c++17")

_smoother = None
_smoother_why_not = ""


def _cxx_compiler() -> str | None:
    for name in (os.environ.get("CXX", ""), "c++", "g++", "clang++"):
        if name and shutil.which(name):
            return name
    return None


def _smoother_sources() -> list[Path]:
    return [SMOOTHER, *sorted((VENDOR / "src").glob("*.cpp"))]


def smoother_path() -> Path:
    """Where the built smoother lives: softlab's cache, keyed by every source and header it is built from."""
    from softlab.plugin_cache import cache_dir

    h = hashlib.sha256(" ".join(CXXFLAGS).encode() + platform.machine().encode())
    for f in [*_smoother_sources(), *sorted((VENDOR / "include" / "ruckig").glob("*.hpp"))]:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return cache_dir() / "kernels" / f"ch4_smoother-{h.hexdigest()[:16]}.so"


def build_smoother() -> Path:
    """Compile ch4_smoother.cpp with ruckig's sources into the cache (once, one compiler per source in parallel);
    its path. Concurrent builds are safe: each compiles in its own folder and the library is moved in atomically."""
    if not SMOOTHER.is_file() or not (VENDOR / "src").is_dir():
        raise SoftlabError("the ch. 4 smoother's sources (ch4_smoother.cpp, vendor/ruckig) are missing from this install",
                           hint=f"reinstall softlab, or set {ENV}=reference")
    out = smoother_path()
    if out.is_file():
        return out
    cxx = _cxx_compiler()
    if cxx is None:
        raise SoftlabError("no C++ compiler (c++, g++ or clang++) to build the ch. 4 controller's smoother",
                           hint=f"install one, or set {ENV}=reference")
    what = "the ch. 4 smoother"
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        objs = Path(tempfile.mkdtemp(prefix="ch4_smoother-", dir=out.parent))
    except OSError as exc:
        raise SoftlabError(f"cannot write {what} into {out.parent}: {exc.strerror or exc}",
                           hint=f"set SOFTLAB_CACHE_DIR to a writable folder, or {ENV}=reference") from None
    try:
        # one compiler per source, as many at once as there are CPUs: the build's wall time, not its CPU, is
        # what the first simulation on a machine waits for
        from concurrent.futures import ThreadPoolExecutor

        def one(i_src):
            i, src = i_src
            o = objs / f"{i}.o"
            try:
                proc = subprocess.run([cxx, *CXXFLAGS, "-c", "-I", str(VENDOR / "include"), "-o", str(o), str(src)],
                                      capture_output=True, text=True, timeout=300)
            except (OSError, subprocess.TimeoutExpired) as exc:
                return o, f"{exc}"
            return o, "" if proc.returncode == 0 else (proc.stderr.strip().splitlines() or ["(no message)"])[0]

        with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
            done = list(pool.map(one, enumerate(_smoother_sources())))
        bad = [why for _, why in done if why]
        if bad:
            raise SoftlabError(f"building {what} with {cxx} failed: {bad[0]}",
                               hint=f"set {ENV}=reference to run the pure-Python kernel")
        return _compile(out, [cxx, *CXXFLAGS, "-o", "{out}", *(str(o) for o, _ in done), "-lm"], cxx, what)
    finally:
        shutil.rmtree(objs, ignore_errors=True)


def _installed_ruckig() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ruckig")
    except PackageNotFoundError:
        return "none"


def load_smoother():
    """The loaded smoother library (built if needed); raises SoftlabError when it cannot be."""
    global _smoother
    if _smoother is None:
        have = _installed_ruckig()
        if have != RUCKIG_VERSION:
            # another ruckig may round differently: the compiled path would no longer be the reference's
            raise SoftlabError(f"the ch. 4 smoother is ruckig {RUCKIG_VERSION}, the reference path's is {have}",
                               hint=f"install ruckig=={RUCKIG_VERSION}, or set {ENV}=reference")
        try:
            lib = ctypes.CDLL(str(build_smoother()))
        except OSError as exc:
            raise SoftlabError(f"loading the ch. 4 smoother failed: {exc}",
                               hint=f"set {ENV}=reference to run the pure-Python kernel") from None
        lib.softlab_ch4_smoother_new.restype = ctypes.c_void_p
        lib.softlab_ch4_smoother_new.argtypes = [ctypes.c_void_p]
        lib.softlab_ch4_smoother_free.restype = None
        lib.softlab_ch4_smoother_free.argtypes = [ctypes.c_void_p]
        for name in ("softlab_ch4_smoother_set", "softlab_ch4_smoother_get"):
            getattr(lib, name).restype = None
            getattr(lib, name).argtypes = [ctypes.c_void_p] * 4
        _smoother = lib
    return _smoother


def smoother():
    """The smoother library the environment asks for, or None (reference, or ``auto`` where it cannot be built:
    the controller's arithmetic is then compiled and ruckig's step runs through its Python wheel)."""
    global _smoother_why_not
    want = choice()
    if want == "reference":
        return None
    if want == "fast":
        return load_smoother()
    try:
        return load_smoother()
    except SoftlabError as exc:
        _smoother_why_not = exc.message
        return None


def smoother_why_not() -> str:
    """Why ``auto`` runs ruckig through its Python wheel ("" when it does not)."""
    return _smoother_why_not


# the state a step leaves that is read every cycle (the plate's pose, the wrench, the time, the normal force)
# is written back as attributes; the rest is read on demand from the vector (:func:`_lazy_class`)
_COLD = {"_xb": (S_XB, 3), "_vb": (S_VB, 3), "_wb": (S_WB, 3), "_qb": (S_QB, 4), "_Rb": (S_RB, 9),
         "_vp": (S_VP, 3), "_wp": (S_WP, 3), "_qp": (S_QP, 4), "_z": (S_Z, 3), "contact_area": (S_CA, 1),
         "slipping": (S_SLIP, 1), "_corner_fields": (S_CF, 12), "hand_wrench": (S_CMD + 6, 6)}
_LAZY: dict[type, type] = {}


def _cold_property(name: str, at: int, n: int) -> property:
    if name == "slipping":
        def get(s):
            return s._T[at] != 0.0

        def put(s, v):
            s._fast.write(at, (1.0 if v else 0.0,))
    elif name == "_corner_fields":
        def get(s):  # None until a contact evaluation after the reset, as the reference keeps it
            return s._T[at:at + n] if s._fast.have_fields else None

        def put(s, v):
            s._fast.have_fields = v is not None
            s._fast.write(at, (0.0,) * n if v is None else v)
    elif name == "hand_wrench":
        def get(s):
            T = s._T
            return T[at:at + 3], T[at + 3:at + 6]

        def put(s, v):
            import numpy as np

            s._fast.write(at, tuple(np.asarray(v, float).reshape(-1).tolist()))
    elif n == 1:
        def get(s):
            return s._T[at]

        def put(s, v):
            s._fast.write(at, (float(v),))
    else:
        def get(s):
            return s._T[at:at + n]

        def put(s, v):
            s._fast.write(at, tuple(v))
    return property(get, put, doc=f"{name}: read from the compiled kernel's state vector")


def _lazy_class(base: type) -> type:
    """``base`` (a TransportSim class) with the cold part of the state read from the kernel's vector."""
    cls = _LAZY.get(base)
    if cls is None:
        ns = {name: _cold_property(name, at, n) for name, (at, n) in _COLD.items()}
        ns["__doc__"] = base.__doc__
        cls = _LAZY[base] = type(base.__name__, (base,), ns)
    return cls


class Compiled:
    """A :class:`~.world.TransportSim`'s step through the C substep: its state in a vector, stepped there.

    After a step, the state read every cycle (the plate's pose, the wrench,
    the time, the normal force) is written back as the simulator's
    attributes; the rest (box, velocities, bristle, corners) is read on
    demand from the vector through properties of the simulator's class
    (:func:`_lazy_class`), whose setters write into the vector. Python code
    that changes the hot attributes (``reset``, the reference contact) sets
    ``sim._stale`` and the next step copies the state in again.
    """

    def __init__(self, sim, lib):
        import ctypes
        import struct

        self.sim = sim
        P = (ctypes.c_double * N_PARAM)()
        A, Sx, Sy, Ixx, Iyy, Ixy = sim._rect_moments
        J, rho = sim._rect_polar
        P[:] = (sim._ke, sim._de, sim._kt, sim._ct, sim._mu_s, sim._mu_k, sim._tau, sim._weight,
                float(sim.m_eff), *sim._I, *(float(v) for v in sim.half), *(float(v) for v in sim._lh),
                A, Sx, Sy, Ixx, Iyy, Ixy, J, rho, *(float(v) for xy in sim._rect for v in xy))
        self.P = P
        self.S = (ctypes.c_double * N_STATE)()
        self._state_in = struct.Struct(f"{S_CMD}d").pack_into
        self._state_out = struct.Struct(f"{S_CMD}d").unpack_from
        self._state_hand_out = struct.Struct(f"{S_CMD + 12}d").unpack_from  # and the hand's wrench
        self._inputs = struct.Struct("14d").pack_into  # the commanded twist, the hand, the hand flag, h
        self._packers: dict = {}
        self._substep = lib.softlab_ch4_substep
        # the virtual operator's hand in C (softlab_ch4_step): its parameters O, copied after each plan
        if lib.softlab_ch4_operator_layout() != N_OP:
            raise SoftlabError("the ch. 4 kernel's operator layout does not match fast_kernel.py",
                               hint=f"set {ENV}=reference, and report it")
        self.O = (ctypes.c_double * N_OP)()
        self._op_in = struct.Struct(f"{N_OP}d").pack_into
        self._cmd_in = struct.Struct("6d").pack_into
        self._hh_in = struct.Struct("d").pack_into
        self._step = lib.softlab_ch4_step
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
        self._step.restype = None
        self._args = (ctypes.addressof(self.S), ctypes.addressof(P), ctypes.addressof(self.O))
        # many whole control cycles in one call (softlab_ch4_cycles; the trial's batch, batch.py)
        self._cycles = lib.softlab_ch4_cycles
        self._cycles.argtypes = [ctypes.c_void_p] * 9
        self._cycles.restype = ctypes.c_int
        self.cycles_layout = lib.softlab_ch4_cycles_layout()
        self._op = None  # the operator whose parameters O holds, and after how many of its plans
        self._op_plans = -1
        from .operator import Operator

        self._Operator = Operator
        self.have_fields = False  # the contact's corner fields exist (a contact was evaluated since the reset)
        sim._T = self._state_hand_out(self.S)
        sim.__class__ = _lazy_class(type(sim))

    def write(self, at: int, values: tuple) -> None:
        """Set part of the state vector (a cold attribute's setter) and re-read it."""
        struct_pack = self._packers.get(len(values))
        if struct_pack is None:
            import struct

            struct_pack = self._packers[len(values)] = struct.Struct(f"{len(values)}d").pack_into
        struct_pack(self.S, at * 8, *values)
        self.sim._T = self._state_hand_out(self.S)

    def push(self) -> None:
        """Copy the simulator's state into the kernel's vector (after a reset or a reference contact)."""
        s = self.sim
        self._state_in(self.S, 0, *s._xb, *s._vb, *s._wb, *s._qb, *s._Rb, *s._xp, *s._vp, *s._wp, *s._qp, *s._Rp,
                       *s._z, 1.0 if s.slipping else 0.0, s.t, s.normal_force, s.contact_area, *s._wrench,
                       *(s._corner_fields or (0.0,) * 12))
        s._T = self._state_hand_out(self.S)
        s._stale = False

    def push_operator(self, op) -> None:
        """The virtual operator's impedance parameters into O (after each of its plans)."""
        u = op._u
        self._op_in(self.O, 0, op._since_plan, op.hz, *op._xG, *op._vG, 0.0 if u is None else 1.0,
                    *(u or (0.0, 0.0, 0.0)), op._tolerance, *op._K, *op._D, op._push, op._grip_load, op.push_factor,
                    *op._noise, op._carried, *op._Rref, op.k_rot, op.D_r, *op._wref)
        self._op, self._op_plans = op, op.plans

    def step(self, dt: float) -> None:
        """``TransportSim.step`` with the compiled substep; a virtual operator's hand is computed in C too,
        any other hand's impedance (a test's stand-in) in Python.

        The impedance reads only the box's state, which the substep's
        end-effector lag and contact leave unchanged: computing it before the
        substep gives what ``TransportSim._substep`` computes mid-way.
        """
        sim = self.sim
        n = sim._substeps
        h = dt if n == 1 else dt / n
        sim._h = h
        if sim._stale:
            self.push()
        S, out = self.S, self._state_hand_out
        op = sim.operator
        if type(op) is self._Operator:
            if op is not self._op or op.plans != self._op_plans:
                self.push_operator(op)
            else:
                self.O[0] = op._since_plan
            self._cmd_in(S, S_CMD * 8, *sim._cmd)
            self._hh_in(S, (S_CMD + 13) * 8, h)
            self._step(*self._args, n)
            sim._T = T = out(S)
            sim._xp, sim._Rp, sim._wrench, sim.t, sim.normal_force = T[22:25], T[35:44], T[51:57], T[48], T[49]
            self.have_fields = True
            op.after_step(sim, dt)
            return
        P, inputs, at, substep = self.P, self._inputs, S_CMD * 8, self._substep
        for _ in range(n):
            if op is not None:
                (f0, f1, f2), (m0, m1, m2) = op.impedance(sim)
                inputs(S, at, *sim._cmd, f0, f1, f2, m0, m1, m2, 1.0, h)
            else:
                inputs(S, at, *sim._cmd, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, h)
            substep(S, P)
            sim._T = T = out(S)
            sim._xp, sim._Rp, sim._wrench, sim.t, sim.normal_force = T[22:25], T[35:44], T[51:57], T[48], T[49]
            self.have_fields = True
        if op is not None:
            op.after_step(sim, dt)
