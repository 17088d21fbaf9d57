"""softlab: terminal-first, plugin-based lab orchestration for soft-interaction robotics.

Importing this package is cheap on purpose: it pulls in nothing heavy (no
pydantic, numpy, torch, mujoco or textual), so the CLI starts fast.
"""

__version__ = "0.1.0"
