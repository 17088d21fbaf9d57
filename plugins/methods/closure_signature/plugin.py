"""Closure Signature plugin: registers the soft hands (SoftHand, RBO Hand 2), the free-space hand world and the method.

Kept light: the hook implementations import their classes when called (the
registries load once), and those modules import no heavy library at top level.
"""

from __future__ import annotations

from softlab.hookspecs import hookimpl


@hookimpl
def register_hands(register):
    from softlab_plugins.hands.pisa_iit_softhand.device import PisaIitSoftHand
    from softlab_plugins.hands.rbo_hand2.device import RboHand2

    register(PisaIitSoftHand)
    register(RboHand2)


@hookimpl
def register_worlds(register):
    from .simhand import FreeSpaceWorld

    register(FreeSpaceWorld)


@hookimpl
def register_methods(register):
    from .method import ClosureSignatureMethod

    register(ClosureSignatureMethod)


@hookimpl
def report_sections(run):
    if run.method != "closure_signature":
        return []
    from .report import sections

    return sections(run)


@hookimpl
def thesis_results():
    """The thesis's numbers of ch. 1 for ``softlab reproduce thesis`` (the data file beside this module)."""
    from pathlib import Path

    return [Path(__file__).with_name("thesis_ch1.yaml")]
