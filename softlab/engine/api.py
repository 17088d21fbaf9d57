"""The plugin contracts' old address: they live in :mod:`softlab.api`, below every layer that uses them.

``softlab.protocol`` and ``softlab.hardware`` need the contract types
(TrialSpec, Tick, EmergencyStop ...) but sit below the engine, so the types
moved to the low module ``softlab.api``; this module re-exports them for
plugins written against ``softlab.engine.api``.
"""

from softlab.api import (  # noqa: F401
    NoOptions, TrialAborted, EmergencyStop, TrialSpec, ParticipantState, TrialResult, Tick, LoopStats, TrialContext, PluginBase, Method, World, Criterion, Metric, EngineControl,
)
