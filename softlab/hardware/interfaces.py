"""Device interfaces as small runtime-checkable Protocols, and the base class device plugins use.

A device plugin class (registered with ``register_arms``, ``register_sensors``
...) subclasses :class:`DevicePlugin`: it has a ``name``, a ``summary``, an
``Options`` model, the ``backends`` it offers, and ``build()`` returning a
device object that meets one of the Protocols below. Devices know nothing of
trials or the store. Units are SI; arrays are numpy float64.
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

from pydantic import BaseModel, ConfigDict


class NoOptions(BaseModel):
    """No options."""

    model_config = ConfigDict(extra="forbid")


@runtime_checkable
class Device(Protocol):
    """What every device can do: go to its safe state and close."""

    def safe_state(self) -> None:
        """Zero velocity, magnets off, valves closed: safe to approach. Must never raise."""

    def close(self) -> None:
        """Release the connection; after safe_state."""


@runtime_checkable
class Arm(Device, Protocol):
    """A velocity-controlled manipulator end-effector."""

    def command_twist(self, twist: Any) -> None:
        """Command the end-effector twist [vx, vy, vz, wx, wy, wz] (m/s, rad/s) in the base frame."""

    def pose(self) -> Any:
        """Current end-effector pose as a 4x4 homogeneous matrix (m)."""


@runtime_checkable
class ForceTorqueSensor(Device, Protocol):
    """A six-axis force/torque sensor."""

    def read(self) -> tuple[Any, float]:
        """The latest wrench [fx, fy, fz, mx, my, mz] (N, N·m) in the sensor frame and its timestamp (s, device clock)."""

    def tare(self) -> None:
        """Take the current reading as zero."""


@runtime_checkable
class Hand(Device, Protocol):
    """A hand driven by one or more synergy/actuation inputs in [0, 1]."""

    def set_closure(self, closure: Any) -> None:
        """Command the closure input(s) in [0, 1]."""

    def closure(self) -> Any:
        """The measured closure input(s) in [0, 1]."""


@runtime_checkable
class Gripper(Device, Protocol):
    """A jaw gripper, optionally with an electromagnet."""

    def set_opening(self, width: float) -> None:
        """Command the jaw opening (m)."""

    def opening(self) -> float:
        """Measured jaw opening (m)."""


@runtime_checkable
class Electromagnet(Device, Protocol):
    """A coil whose current is commanded."""

    def set_current(self, current: float) -> None:
        """Command the coil current (A); 0 is off."""


@runtime_checkable
class PointSource(Device, Protocol):
    """Anything that yields samples of named points or touches: motion capture, touchscreens."""

    def poll(self) -> list[dict]:
        """Samples since the last poll, each a dict with at least 't' (s)."""


class DevicePlugin:
    """Base of device plugin classes. Subclasses set name, summary, Options and backends."""

    kind: ClassVar[str] = "sensor"
    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    Options: ClassVar[type[BaseModel]] = NoOptions
    backends: ClassVar[tuple[str, ...]] = ("sim",)

    @classmethod
    def options_from(cls, options: BaseModel | dict | None) -> BaseModel:
        """The validated Options: as given when already an instance, else validated from a mapping.

        The engine passes validated Options; tests and scripts may pass a dict.
        """
        return options if isinstance(options, cls.Options) else cls.Options.model_validate(options or {})

    @classmethod
    def build(cls, options: BaseModel, backend: str, world: Any | None, role: str) -> Device:
        """Make the device for ``backend`` ('sim' gets the run's world, 'real' gets None)."""
        raise NotImplementedError

    @classmethod
    def backend_problem(cls, options: BaseModel, backend: str) -> tuple[str, str] | None:
        """(what is wrong, what to do) when these options do not do for ``backend`` (checked at validation)."""
        return None

    @classmethod
    def endpoints(cls, options: BaseModel) -> list[Endpoint]:
        """What the real backend connects to with these options, for ``softlab doctor`` (none by default)."""
        return []


class Endpoint(NamedTuple):
    """One link of a real device: ``kind`` "tcp" or "udp" (``address`` a host, with ``port``) or "serial"
    (``address`` a device path, port 0); ``what`` says what it is for (e.g. "rosbridge websocket")."""

    kind: str
    address: str
    port: int
    what: str
