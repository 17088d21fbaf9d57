"""`softlab plugins new`: writes a ready-to-install plugin package for a lab's own device or method.

The package has a pyproject declaring the ``softlab`` entry point, a plugin
module whose class carries ``name``, ``summary`` and an ``Options`` model, and
a test that passes as generated (it uses the opt-in ``softlab.testing``
fixtures). After ``pip install -e <folder>`` the plugin is listed by
``softlab plugins`` and usable in protocols.
"""

from __future__ import annotations

import keyword
import re
import shutil
from pathlib import Path
from string import Template

from softlab.errors import SoftlabError, did_you_mean
from softlab.plugins import KINDS

NAME_RE = re.compile(r"^[a-z][a-z0-9_]{1,40}$")

_PYPROJECT = Template('''[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "softlab-$dashed"
version = "0.1.0"
description = "$summary"
requires-python = ">=3.11"
dependencies = ["softlab"]

[project.optional-dependencies]
test = ["pytest"]

# softlab finds plugins through this entry-point group.
[project.entry-points.softlab]
$name = "softlab_$name.plugin"

[tool.setuptools.packages.find]
where = ["src"]
''')

_README = Template('''# softlab-$dashed

$summary

```bash
pip install -e .            # registers the plugin with softlab
softlab plugins --kind $kind   # lists it with its options
python -m pytest            # runs its test
```

Edit `src/softlab_$name/plugin.py`: the `Options` model's fields are what a
protocol may set under `options:`; every field needs a description.
''')

_DEVICE_BODIES = {
    "gripper": '''
class ${cls}Device:
    """The device object: meets softlab.hardware.interfaces.Gripper."""

    def __init__(self, options: "${cls}.Options", backend: str):
        self.options = options
        self.backend = backend
        self._opening = options.max_opening

    def set_opening(self, width: float) -> None:
        # a real backend sends the command to the hardware here
        self._opening = min(max(float(width), 0.0), self.options.max_opening)

    def opening(self) -> float:
        return self._opening

    def safe_state(self) -> None:
        self._opening = self.options.max_opening  # open jaws hold nothing

    def close(self) -> None:
        pass


class ${cls}(DevicePlugin):
    """$summary"""

    kind = "gripper"
    name = "$name"
    summary = "$summary"
    backends = ("sim",)

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        max_opening: float = Field(0.10, gt=0, description="largest jaw opening (m)")

    @classmethod
    def build(cls, options, backend, world, role):
        return ${cls}Device(options, backend)
''',
    "hand": '''
class ${cls}Device:
    """The device object: meets softlab.hardware.interfaces.Hand."""

    def __init__(self, options: "${cls}.Options", backend: str):
        self.options = options
        self._closure = 0.0

    def set_closure(self, closure) -> None:
        self._closure = min(max(float(closure), 0.0), 1.0)

    def closure(self):
        return self._closure

    def safe_state(self) -> None:
        self._closure = 0.0  # open hand

    def close(self) -> None:
        pass


class ${cls}(DevicePlugin):
    """$summary"""

    kind = "hand"
    name = "$name"
    summary = "$summary"
    backends = ("sim",)

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        fingers: int = Field(5, ge=1, le=10, description="number of fingers")

    @classmethod
    def build(cls, options, backend, world, role):
        return ${cls}Device(options, backend)
''',
    "arm": '''
class ${cls}Device:
    """The device object: meets softlab.hardware.interfaces.Arm."""

    def __init__(self, options: "${cls}.Options", backend: str):
        import numpy as np

        self._np = np
        self._pose = np.eye(4)
        self._twist = np.zeros(6)

    def command_twist(self, twist) -> None:
        self._twist = self._np.asarray(twist, dtype=float)

    def pose(self):
        return self._pose.copy()

    def safe_state(self) -> None:
        self._twist = self._np.zeros(6)

    def close(self) -> None:
        pass


class ${cls}(DevicePlugin):
    """$summary"""

    kind = "arm"
    name = "$name"
    summary = "$summary"
    backends = ("sim",)

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        rate_hz: float = Field(100.0, gt=0, description="command rate the arm expects (Hz)")

    @classmethod
    def build(cls, options, backend, world, role):
        return ${cls}Device(options, backend)
''',
    "sensor": '''
class ${cls}Device:
    """The device object: meets softlab.hardware.interfaces.ForceTorqueSensor."""

    def __init__(self, options: "${cls}.Options", backend: str):
        import numpy as np

        self._np = np
        self._bias = np.zeros(6)
        self._dt = 1.0 / options.rate_hz
        self._t = 0.0

    def read(self):
        # a real backend returns the latest sample from the hardware here
        self._t += self._dt
        return self._np.zeros(6) - self._bias, self._t

    def tare(self) -> None:
        self._bias = self._np.zeros(6)

    def safe_state(self) -> None:
        pass

    def close(self) -> None:
        pass


class ${cls}(DevicePlugin):
    """$summary"""

    kind = "sensor"
    name = "$name"
    summary = "$summary"
    backends = ("sim",)

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        rate_hz: float = Field(1000.0, gt=0, description="sampling rate (Hz)")

    @classmethod
    def build(cls, options, backend, world, role):
        return ${cls}Device(options, backend)
''',
}

_OTHER_BODIES = {
    "method": '''
class ${cls}(Method):
    """$summary"""

    name = "$name"
    summary = "$summary"
    roles = {}  # rig role -> device Protocol name, e.g. {"gripper": "Gripper"}

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        duration: float = Field(1.0, gt=0, description="trial length (s)")

    def run_trial(self, ctx) -> TrialResult:
        ctx.state("wait")
        ctx.clock.sleep(self.options.duration)
        return TrialResult(success=True, outcome="done", metrics={"duration": self.options.duration})
''',
    "world": '''
class ${cls}(World):
    """$summary"""

    name = "$name"
    summary = "$summary"

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        gravity: float = Field(9.81, description="gravity (m/s^2)")

    def reset(self, trial, participant) -> None:
        self.time = 0.0

    def step(self, dt: float) -> None:
        self.time = getattr(self, "time", 0.0) + dt
''',
    "criterion": '''
class ${cls}(Criterion):
    """$summary"""

    name = "$name"
    summary = "$summary"

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        metric: str = Field("duration", description="metric to compare")
        max_value: float = Field(10.0, description="success when the metric is at most this")

    def evaluate(self, result, streams, trial):
        value = result.metrics.get(self.options.metric)
        return None if value is None else value <= self.options.max_value
''',
    "metric": '''
class ${cls}(Metric):
    """$summary"""

    name = "$name"
    summary = "$summary"

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        stream: str = Field("signal", description="stream whose rows are counted")

    def evaluate(self, result, streams, trial):
        data = streams.get(self.options.stream)
        return {"$name": float(len(data["t"])) if data else 0.0}
''',
    "executor": '''
class ${cls}:
    """$summary"""

    name = "$name"
    summary = "$summary"

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        max_workers: int = Field(2, ge=1, description="parallel workers")

    def __init__(self, options=None):
        self.options = options or self.Options()

    def create(self, max_workers=None):
        from concurrent.futures import ThreadPoolExecutor

        return ThreadPoolExecutor(max_workers=max_workers or self.options.max_workers)
''',
}

_IMPORTS = {
    "device": "from softlab.hardware.interfaces import DevicePlugin",
    "method": "from softlab.api import Method, TrialResult",
    "world": "from softlab.api import World",
    "criterion": "from softlab.api import Criterion",
    "metric": "from softlab.api import Metric",
    "executor": "",
}

_PLUGIN = Template('''"""softlab plugin: $summary

softlab loads this module through the entry point in pyproject.toml and calls
its hook implementations once, when the registries are built.
"""

from pydantic import BaseModel, ConfigDict, Field

from softlab.hookspecs import hookimpl
$imports

$body

@hookimpl
def $hook(register):
    register(${cls})
''')

_TEST = Template('''"""Tests for the $name plugin, using softlab's opt-in fixtures."""

import pytest

from softlab_$name import plugin

pytest_plugins = ["softlab.testing"]


def test_registered(softlab_plugins):
    softlab_plugins.add(plugin, name="$name-under-test")
    item = softlab_plugins.get("$kind", "$name")
    assert item.cls is plugin.${cls}


def test_options_are_validated():
    cls = plugin.${cls}
    with pytest.raises(Exception):
        cls.Options(unknown_option=1)
    assert cls.Options().model_dump()  # defaults are valid
$extra
''')

_EXTRA_TESTS = {
    "gripper": '''

def test_sim_gripper_clamps_and_opens_in_safe_state():
    cls = plugin.${cls}
    dev = cls.build(cls.Options(), "sim", None, "gripper")
    dev.set_opening(1.0)
    assert dev.opening() == pytest.approx(cls.Options().max_opening)
    dev.set_opening(0.01)
    dev.safe_state()
    assert dev.opening() == pytest.approx(cls.Options().max_opening)
''',
    "hand": '''

def test_sim_hand_opens_in_safe_state():
    cls = plugin.${cls}
    dev = cls.build(cls.Options(), "sim", None, "hand")
    dev.set_closure(2.0)
    assert dev.closure() == 1.0
    dev.safe_state()
    assert dev.closure() == 0.0
''',
    "method": '''

def test_trial_reports_success(softlab_fake_context):
    method = plugin.${cls}()
    result = method.run_trial(softlab_fake_context())
    assert result.success is True
''',
}


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_"))


def scaffold(kind: str, name: str, directory: Path, force: bool = False) -> Path:
    """Write the package for a plugin of ``kind`` called ``name`` under ``directory``; return its folder."""
    if kind not in KINDS:
        raise SoftlabError(f"unknown plugin kind '{kind}'", hint=did_you_mean(kind, KINDS))
    if not NAME_RE.match(name) or keyword.iskeyword(name):
        raise SoftlabError(
            f"'{name}' is not a valid plugin name",
            hint="use lower_snake_case: a letter, then letters, digits or _ (2–41 characters)",
        )
    target = Path(directory) / f"softlab-{name.replace('_', '-')}"
    if target.exists():
        if not force:
            raise SoftlabError(f"{target} already exists", hint="choose another --dir or pass --force")
        shutil.rmtree(target)
    cls = _camel(name)
    summary = f"A {kind} plugin for softlab ({name})."
    if kind in _DEVICE_BODIES:
        body = Template(_DEVICE_BODIES[kind]).substitute(cls=cls, name=name, summary=summary)
        imports = _IMPORTS["device"]
    else:
        body = Template(_OTHER_BODIES[kind]).substitute(cls=cls, name=name, summary=summary)
        imports = _IMPORTS[kind]
    subs = dict(name=name, dashed=name.replace("_", "-"), kind=kind, cls=cls, summary=summary)
    pkg = target / "src" / f"softlab_{name}"
    (target / "tests").mkdir(parents=True)
    pkg.mkdir(parents=True)
    (target / "pyproject.toml").write_text(_PYPROJECT.substitute(subs))
    (target / "README.md").write_text(_README.substitute(subs))
    (pkg / "__init__.py").write_text(f'"""softlab plugin package for {name}."""\n')
    (pkg / "plugin.py").write_text(
        _PLUGIN.substitute(subs, imports=imports, body=body.strip("\n") + "\n", hook=KINDS[kind])
    )
    extra = Template(_EXTRA_TESTS.get(kind, "")).substitute(cls=cls)
    (target / "tests" / f"test_{name}.py").write_text(_TEST.substitute(subs, extra=extra))
    return target
