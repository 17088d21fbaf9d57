"""The ``ati_netft`` device: an ATI Net F/T six-axis sensor, sim (a world's plate wrench) or RDT over UDP.

sim: the world's patch wrench (the load on the plate, at C, plate frame)
plus a constant bias and white noise; ``stall_at_s`` freezes it (stale
data) for fault tests. The world must have a ``sim`` with ``_wrench``,
``wrench_plate``, ``t`` and ``trial_seed`` (the cooperative_transport_world),
or with ``wrist_wrench()``, ``t`` and ``trial_seed`` (the ch. 1 tabletop: the
contact load on the hand, wrist frame).

real: Raw Data Transfer over UDP (port 49152, big-endian): request
``!HHI`` = (0x1234, command, count); command 2 starts an endless stream
(count 0), 0 stops it, 0x42 sets the sensor's bias; records ``!3I6i`` =
rdt_sequence, ft_sequence, status, Fx Fy Fz Tx Ty Tz in counts, divided by
counts-per-force/torque (options, or cfgcpf/cfgcpt from
``http://<host>/netftapi2.xml`` when ``fetch_calibration``). Lost packets
are counted with the signed 32-bit difference of rdt_sequence. The
wrench is moved from the sensor origin to C (``contact_offset`` along the
sensor's z). Safe state: stop the stream.

Used by the ch. 4 cooperative-grasping rig and the ch. 1 tabletop.
"""

from __future__ import annotations

import re
import socket
import struct
import threading
import time
from typing import Any
from weakref import WeakKeyDictionary

from pydantic import BaseModel, ConfigDict, Field, field_validator

from softlab.lazyimport import module
from softlab.errors import DeviceFault, SoftlabError
from softlab.hardware.interfaces import DevicePlugin, Endpoint
from softlab_plugins.simworld import need_sim

np = module("numpy")  # imported on first use: validating a protocol needs this module's classes, not numpy

RDT_REQUEST = struct.Struct("!HHI")
RDT_RECORD = struct.Struct("!3I6i")
RDT_HEADER = 0x1234
CMD_STOP, CMD_STREAM, CMD_BIAS = 0, 2, 0x42


def check_host(host: str) -> str:
    """A host name (RFC 1123 labels) or an IPv4 address, nothing else (no scheme, port, path or spaces)."""
    import ipaddress

    if isinstance(host, str) and len(host) <= 253:
        try:
            ipaddress.IPv4Address(host)
            return host
        except ValueError:
            pass
        labels = host.split(".")
        if all(re.fullmatch(r"[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?", lab) for lab in labels) \
                and not labels[-1].isdigit():
            return host
    raise ValueError(f"{host!r} is not a host name or IPv4 address (e.g. 192.168.1.1): no scheme, port or path")


# -- force/torque sensor ---------------------------------------------------------------
class SimFTOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    noise_force: float = Field(0.05, ge=0, description="N rms white noise per force channel")
    noise_torque: float = Field(0.0025, ge=0, description="N·m rms white noise per torque channel")
    bias: list[float] = Field([0.3, -0.2, 0.5, 0.01, -0.02, 0.005], min_length=6, max_length=6,
                              description="N, N·m: constant offset (the plate's weight, drift), removed by tare")
    stall_at_s: float | None = Field(None, ge=0, description="s: the readings freeze from this time (stale-data test)")
    seed: int = Field(0, ge=0, description="noise seed (combined with the world's)")


_BY_SIM: WeakKeyDictionary = WeakKeyDictionary()  # sim -> the SimNetFT last built on it


def sim_sensor(sim: Any) -> "SimNetFT | None":
    """The SimNetFT last built on ``sim`` (None: none): a compiled batch of control cycles that computes
    its samples itself checks that the method's F/T device is this one behind at most a plain guard."""
    return _BY_SIM.get(sim)


class SimNetFT:
    """The world's plate wrench as a ForceTorqueSensor."""

    def __init__(self, sim: Any, o: SimFTOptions, seed: int = 0):
        self.sim = sim
        # the tabletop's sim computes its wrench on demand (wrist_wrench()); the transport world keeps _wrench
        self._wrist_wrench = getattr(sim, "wrist_wrench", None)
        self.o = o
        self.rng = np.random.default_rng([o.seed, seed, 0x47])
        self.bias = np.asarray(o.bias, float)
        self.offset = np.zeros(6)
        self.sigma = np.array([o.noise_force] * 3 + [o.noise_torque] * 3)
        self._frozen: tuple[np.ndarray, float] | None = None
        self._stall = o.stall_at_s
        self._draw_noise()
        self._bias_minus_offset = (self.bias - self.offset).tolist()
        # found by a compiled batch of cycles through its sim (sim_sensor), never through the method
        try:
            _BY_SIM[sim] = self
        except TypeError:  # a sim that takes no weak reference: no batch finds this sensor
            pass

    def _draw_noise(self) -> None:
        """The next 4096 samples of white noise, scaled by the channels' sigma, as rows of Python floats."""
        self._noise = self.rng.standard_normal((4096, 6))
        self._scaled = self._noise * self.sigma  # C-ordered float64: a compiled batch of cycles reads it
        # as Python floats once reads go through Python (a compiled batch of cycles reads _scaled itself):
        # the first few rows one at a time, the whole block from the 16th read of this draw on
        self._rows = None
        self._reads = 0
        self._k = 0

    def read(self) -> tuple[np.ndarray, float]:
        t = self.sim.t
        if self._stall is not None and t >= self._stall:
            if self._frozen is None:
                self._frozen = self._sample(t)
            return self._frozen
        self._frozen = None
        return self._sample(t)

    def _sample(self, t: float) -> tuple[np.ndarray, float]:
        k = self._k
        if k >= 4096:
            self._draw_noise()
            k = 0
        rows = self._rows
        if rows is None:
            self._reads += 1
            if self._reads < 16:
                row = self._scaled[k].tolist()
            else:
                self._rows = rows = self._scaled.tolist()
                row = rows[k]
        else:
            row = rows[k]
        n0, n1, n2, n3, n4, n5 = row
        self._k = k + 1
        # plain floats: six numbers are cheaper in Python than through numpy's per-call overhead
        w0, w1, w2, w3, w4, w5 = self.sim._wrench if self._wrist_wrench is None else self._wrist_wrench()
        b0, b1, b2, b3, b4, b5 = self._bias_minus_offset
        return np.array((w0 + b0 + n0, w1 + b1 + n1, w2 + b2 + n2, w3 + b3 + n3, w4 + b4 + n4, w5 + b5 + n5)), t

    def tare(self) -> None:
        # a tare averages many samples: take the noise-free reading
        self.offset = (self.sim.wrench_plate if self._wrist_wrench is None else self._wrist_wrench()) + self.bias
        self._bias_minus_offset = (self.bias - self.offset).tolist()
        # the method tares at every trial start: restart the noise from the trial's seed, so that
        # a trial's samples do not depend on how many trials this rig ran before (resume)
        self.rng = np.random.default_rng([self.o.seed, getattr(self.sim, "trial_seed", 0) & 0xFFFFFFFFFFFFFFFF, 0x47])
        self._draw_noise()

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class NetFTRealOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    host: str = Field("192.168.1.1", description="Net F/T box address (host name or IPv4)")
    port: int = Field(49152, ge=1, le=65535, description="RDT UDP port")
    counts_per_force: float = Field(1000000.0, gt=0, description="counts per N (cfgcpf)")
    counts_per_torque: float = Field(1000000.0, gt=0, description="counts per N·m (cfgcpt)")
    fetch_calibration: bool = Field(False, description="read cfgcpf/cfgcpt from http://<host>/netftapi2.xml")
    http_port: int = Field(80, ge=1, le=65535)
    hardware_bias: bool = Field(False, description="tare with the sensor's bias command (0x42) instead of in software")
    contact_offset: float = Field(0.0, description="m, from the sensor origin to the patch centre C along sensor z")
    stale_timeout_s: float = Field(0.05, gt=0, le=10, description="s without a record before read() faults")

    _host = field_validator("host")(classmethod(lambda cls, v: check_host(v)))


def fetch_counts(host: str, port: int = 80, timeout: float = 2.0) -> tuple[float, float]:
    """(counts per force, counts per torque) from the Net F/T's netftapi2.xml."""
    import urllib.request
    import xml.etree.ElementTree as ET

    url = f"http://{host}:{port}/netftapi2.xml"
    try:
        with urllib.request.urlopen(url, timeout=timeout) as resp:
            root = ET.fromstring(resp.read())
        return float(root.findtext("cfgcpf")), float(root.findtext("cfgcpt"))
    except Exception as exc:
        raise DeviceFault(f"cannot read the Net F/T calibration from {url}: {exc}", device="ati_netft",
                          kind="connection") from exc


def shift_wrench(w: np.ndarray, offset: float) -> np.ndarray:
    """Move a wrench from the sensor origin to a point `offset` m along its z axis: m_C = m_S - r x f."""
    out = w.copy()
    # r = (0, 0, offset): r x f = (-offset fy, offset fx, 0)
    out[3] = w[3] + offset * w[1]
    out[4] = w[4] - offset * w[0]
    return out


def seq_diff(new: int, old: int) -> int:
    """Signed difference of two uint32 sequence numbers (wrap-around safe)."""
    d = (int(new) - int(old)) & 0xFFFFFFFF
    return d - 0x100000000 if d >= 0x80000000 else d


class NetFTReal:
    """ATI Net F/T over RDT/UDP: a receiving thread keeps the latest record."""

    # send() puts a raw RDT command on the wire: a command for the limit guard (refused after the latch)
    COMMANDS = {"send": None}

    def __init__(self, o: NetFTRealOptions):
        self.o = o
        cpf, cpt = (o.counts_per_force, o.counts_per_torque)
        if o.fetch_calibration:
            cpf, cpt = fetch_counts(o.host, o.http_port)
        self.scale = np.array([1.0 / cpf] * 3 + [1.0 / cpt] * 3)
        self.addr = (o.host, o.port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(0.05)
        self.sock.connect(self.addr)
        self._lock = threading.Lock()
        self._latest: np.ndarray | None = None
        self._stamp = 0.0
        self._seq: int | None = None
        self.lost = 0
        self.received = 0
        self.short = 0  # datagrams shorter than a record
        self.status = 0
        self.offset = np.zeros(6)
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._loop, name="netft-rdt", daemon=True)
        self._thread.start()
        self._streaming = True
        self.send(CMD_STREAM, 0)

    def send(self, command: int, count: int = 0) -> None:
        try:
            self.sock.send(RDT_REQUEST.pack(RDT_HEADER, command, count))
        except OSError as exc:
            raise DeviceFault(f"cannot send to the Net F/T at {self.addr}: {exc}", device="ati_netft",
                              kind="connection") from exc

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(2048)
            except socket.timeout:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                time.sleep(0.01)
                continue
            self.on_datagram(data)

    def on_datagram(self, data: bytes) -> bool:
        """Take one UDP datagram from the box; True when it became the latest reading.

        Shorter than an RDT record: ignored (counted in ``short``); a duplicate or
        reordered record (its rdt_sequence not newer): ignored, the newer one kept.
        """
        if len(data) < RDT_RECORD.size:
            self.short += 1
            return False
        rec = RDT_RECORD.unpack_from(data)
        seq = rec[0]
        with self._lock:
            if self._seq is not None:
                d = seq_diff(seq, self._seq)
                if d <= 0:  # duplicate or reordered: keep the newer one we have
                    return False
                self.lost += d - 1
            self._seq = seq
            self.received += 1
            self.status = rec[2]
            w = np.asarray(rec[3:], float) * self.scale
            self._latest = shift_wrench(w, self.o.contact_offset) if self.o.contact_offset else w
            self._stamp = time.monotonic() - self._t0
        return True

    def read(self) -> tuple[np.ndarray, float]:
        with self._lock:
            latest, stamp = self._latest, self._stamp
        now = time.monotonic() - self._t0
        if latest is None or now - stamp > self.o.stale_timeout_s:
            raise DeviceFault(f"no Net F/T record for {self.o.stale_timeout_s * 1000:.0f} ms", device="ati_netft",
                              kind="stale")
        return latest - self.offset, stamp

    def tare(self) -> None:
        # the rig rests between trials (safe_state stops the stream): a trial starts by taring, so the
        # stream restarts here, and the tare waits for a record that came after the restart
        restarted = not self._streaming
        if restarted:
            with self._lock:
                self._seq = None  # a new stream numbers its records from the start again
            self.send(CMD_STREAM, 0)
            self._streaming = True
        with self._lock:
            received = self.received
        if self.o.hardware_bias:
            self.send(CMD_BIAS, 0)
            self.offset = np.zeros(6)
        deadline = time.monotonic() + max(0.5, 4 * self.o.stale_timeout_s)
        while True:
            with self._lock:
                latest, fresh = self._latest, self.received > received or not restarted
            if latest is not None and fresh:
                if not self.o.hardware_bias:
                    self.offset = latest.copy()
                return
            if time.monotonic() > deadline:
                raise DeviceFault("no Net F/T record to tare with", device="ati_netft", kind="stale")
            time.sleep(0.005)

    def safe_state(self) -> None:
        self._streaming = False
        try:
            self.send(CMD_STOP, 0)
        except Exception:
            pass

    def close(self) -> None:
        self.safe_state()
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.sock.close()


class NetFTOptions(BaseModel):
    """Options of the ati_netft device."""

    model_config = ConfigDict(extra="forbid")
    sim: SimFTOptions = Field(default_factory=SimFTOptions, description="sim backend")
    real: NetFTRealOptions = Field(default_factory=NetFTRealOptions, description="real backend (RDT over UDP)")


class NetFT(DevicePlugin):
    """ATI Net F/T six-axis sensor: the world's plate wrench with noise (sim) or RDT over UDP (real)."""

    kind = "sensor"
    name = "ati_netft"
    summary = "ATI Net F/T: sim plate wrench with bias and noise, or the RDT UDP stream"
    Options = NetFTOptions
    backends = ("sim", "real")

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str):
        opts = cls.options_from(options)
        if backend == "sim":
            return SimNetFT(need_sim(world, cls.name), opts.sim, seed=int(getattr(world, "seed", 0) or 0))
        if backend == "real":
            return NetFTReal(opts.real)
        raise SoftlabError(f"ati_netft has no backend '{backend}'", hint="use sim or real")

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        r = cls.options_from(options).real
        out = [Endpoint("udp", r.host, r.port, "Net F/T RDT stream")]
        if r.fetch_calibration:
            out.append(Endpoint("tcp", r.host, r.http_port, "Net F/T calibration (netftapi2.xml)"))
        return out
