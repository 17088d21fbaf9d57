"""Package and plugin versions stored with every run (what produced these data)."""

from __future__ import annotations

import platform
from importlib import metadata
from typing import Any


def package_versions(pm: Any, protocol: Any) -> dict[str, str]:
    import softlab

    out = {"softlab": softlab.__version__, "python": platform.python_version()}
    for pkg in ("numpy", "pydantic", "pluggy", "scipy", "mujoco", "torch"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    used: list[tuple[str, str]] = [("method", protocol.method.plugin)]
    if protocol.world is not None:
        used.append(("world", protocol.world.plugin))
    if protocol.success is not None and protocol.success.plugin != "operator":
        used.append(("criterion", protocol.success.plugin))
    used += [("metric", m.plugin) for m in protocol.metrics]
    for kind, name in used:
        try:
            reg = pm.get(kind, name)
            out[f"{kind}:{name}"] = f"{reg.plugin} ({reg.origin} {reg.version or ''})".strip()
        except Exception:
            pass
    return out
