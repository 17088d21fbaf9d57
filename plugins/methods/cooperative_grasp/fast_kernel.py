"""The transport world's compiled substep: ch4_kernel.c, built on first use into softlab's cache, loaded with ctypes.

The pure-Python substep in :mod:`.world` is the readable reference; the C
file is its transcription, operation for operation, compiled without
``-ffast-math`` and with ``-ffp-contract=off`` so that it gives the same
doubles bit for bit (tests/ch4/test_fast_kernel.py). Why ctypes over a C
file rather than numba or an extension built at install time: no new
dependency and no import cost on the CLI's start-up path (this module is
imported by the world, when a simulation starts), a build of about a
tenth of a second once per source version (cached under
``softlab.plugin_cache.cache_dir()/kernels``, keyed by the source's hash),
and an editable install needs no rebuild step.

``SOFTLAB_CH4_KERNEL`` selects the kernel: ``auto`` (the default: the C
kernel where a C compiler builds it, else the reference), ``fast`` (the C
kernel, or an error saying why not) or ``reference`` (pure Python).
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
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
    os.close(fd)
    try:
        proc = subprocess.run([cc, *FLAGS, "-o", tmp, str(SOURCE), "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            first = (proc.stderr.strip().splitlines() or ["(no message)"])[0]
            raise SoftlabError(f"building the ch. 4 kernel with {cc} failed: {first}",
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
