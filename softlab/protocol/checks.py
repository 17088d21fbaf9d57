"""Cross-reference checks of a schema-valid protocol: the design must be one that can be run.

Each check returns Problems whose location carries only the key path; the
loader fills in the file, line and column from the YAML node map. The same
checks guard :func:`softlab.protocol.schedule.expand`, so a schedule is never
built from an inconsistent design.
"""

from __future__ import annotations

import re
from math import prod

from softlab.errors import Location, Problem, did_you_mean
from softlab.protocol.schema import Protocol

NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
MAX_TRIALS = 1_000_000  # a schedule beyond this is a typo, not an experiment


def _p(path: tuple, message: str, hint: str | None = None) -> Problem:
    return Problem(message, Location(path=tuple(path)), hint)


def counterbalance_rows(scheme: str, n_levels: int) -> int:
    """How many distinct level orders a counterbalancing scheme uses (the square's rows)."""
    if scheme == "none" or n_levels <= 1:
        return 1
    if scheme == "alternating":
        return n_levels
    return n_levels if n_levels % 2 == 0 else 2 * n_levels


def between_cells(protocol: Protocol) -> int:
    return prod(len(v.levels) for v in protocol.variables.values() if v.between) if any(
        v.between for v in protocol.variables.values()
    ) else 1


def phase_levels(protocol: Protocol, index: int) -> tuple[list[str], dict[str, list]]:
    """(crossed variables, variable -> levels used) of phase `index`, assuming the design is valid."""
    phase = protocol.phases[index]
    within = [n for n, v in protocol.variables.items() if not v.between]
    crossed = list(phase.cross) if phase.cross is not None else within
    used: dict[str, list] = {}
    for name in within:
        var = protocol.variables[name]
        if name in phase.levels:
            want = {str(x) for x in phase.levels[name]}
            used[name] = [lv for lv in var.levels if str(lv) in want]
        else:
            used[name] = list(var.levels)
    return crossed, used


def trials_per_participant(protocol: Protocol, index: int) -> tuple[int, int]:
    """(listed trials, required trials) of phase `index` for one participant."""
    phase = protocol.phases[index]
    crossed, used = phase_levels(protocol, index)
    cells = prod(len(used[v]) for v in crossed if v in used) if crossed else 1
    base = cells * phase.repetitions
    if phase.gate is None:
        return base, base
    g = phase.gate
    return g.max_trials, (g.min_trials if g.min_trials is not None else base)


def design_problems(protocol: Protocol) -> list[Problem]:
    """Every inconsistency of the design, located by key path."""
    out: list[Problem] = []
    variables = protocol.variables
    names = list(variables)
    within = [n for n, v in variables.items() if not v.between]
    level_text = {n: [str(x) for x in v.levels] for n, v in variables.items()}

    for n in names:
        if not NAME.match(n):
            out.append(_p(("variables", n), f"variable name '{n}' is not a plain name",
                          "use a letter, then letters, digits or '_'"))
    for s in protocol.streams:
        if not NAME.match(s):
            out.append(_p(("streams", s), f"stream name '{s}' is not a plain name",
                          "use a letter, then letters, digits or '_'"))

    # -- phases --------------------------------------------------------------
    seen: dict[str, int] = {}
    phase_ok: list[bool] = []
    for i, ph in enumerate(protocol.phases):
        ok = True
        if ph.name in seen:
            out.append(_p(("phases", i, "name"), f"duplicate phase name '{ph.name}' (also phases[{seen[ph.name]}])",
                          "give each phase its own name"))
        seen.setdefault(ph.name, i)
        crossed = list(ph.cross) if ph.cross is not None else within
        for j, v in enumerate(ph.cross or []):
            if v not in variables:
                out.append(_p(("phases", i, "cross", j), f"unknown variable '{v}'", did_you_mean(v, names)))
                ok = False
            elif variables[v].between:
                out.append(_p(("phases", i, "cross", j),
                              f"'{v}' is a between-subject variable: each participant has one level, "
                              "it cannot be crossed",
                              "remove it from cross"))
                ok = False
            elif ph.cross.index(v) != j:
                out.append(_p(("phases", i, "cross", j), f"variable '{v}' is listed twice"))
        for v, lvls in ph.levels.items():
            if v not in variables:
                out.append(_p(("phases", i, "levels", v), f"unknown variable '{v}'", did_you_mean(v, names)))
                ok = False
                continue
            if variables[v].between:
                out.append(_p(("phases", i, "levels", v),
                              f"'{v}' is a between-subject variable: its level comes from the participant's group",
                              "remove it from this phase's levels"))
                ok = False
                continue
            if not lvls:
                out.append(_p(("phases", i, "levels", v), "an empty list of levels", "give at least one level"))
                ok = False
            for k, lv in enumerate(lvls):
                if str(lv) not in level_text[v]:
                    out.append(_p(("phases", i, "levels", v, k), f"'{lv}' is not a level of '{v}'",
                                  did_you_mean(str(lv), level_text[v])))
                    ok = False
            if len({str(x) for x in lvls}) != len(lvls):
                out.append(_p(("phases", i, "levels", v), "a level is listed twice"))
        for v in within:
            if v in crossed:
                continue
            n_here = len(ph.levels[v]) if v in ph.levels else len(variables[v].levels)
            if n_here != 1:
                out.append(_p(("phases", i, "levels", v) if v in ph.levels else ("phases", i),
                              f"phase '{ph.name}' does not cross '{v}', so '{v}' needs exactly one level here "
                              f"(it has {n_here})",
                              f"add '{v}' to cross, or set levels: {{{v}: [{level_text[v][0]}]}}"))
                ok = False
        if ph.gate is not None and ok:
            g = ph.gate
            if g.until == "operator_ready" and g.k is not None:
                out.append(_p(("phases", i, "gate", "k"), "k applies only to until: successes_in_row",
                              "remove k, or use until: successes_in_row"))
            if g.k is not None and g.k > g.max_trials:
                out.append(_p(("phases", i, "gate", "k"),
                              f"{g.k} successes in a row can never happen within max_trials {g.max_trials}",
                              "raise max_trials or lower k"))
        phase_ok.append(ok)

    for i, ph in enumerate(protocol.phases):
        if ph.gate is not None and phase_ok[i]:
            _, required_base = _base(protocol, i)
            if ph.gate.max_trials < required_base:
                out.append(_p(("phases", i, "gate", "max_trials"),
                              f"max_trials {ph.gate.max_trials} is below one round of the phase "
                              f"(repetitions x cells = {required_base})",
                              f"use max_trials >= {required_base}, or fewer repetitions"))

    # -- participants and between-subject groups -------------------------------
    n = len(protocol.participants.id_list())
    n_path = ("participants", "count") if protocol.participants.count is not None else ("participants", "ids")
    groups = between_cells(protocol)
    if groups > n:
        out.append(_p(n_path, f"the between-subject design has {groups} groups but only {n} participants",
                      f"use at least {groups} participants (a multiple of {groups} keeps groups equal)"))

    # -- counterbalancing ------------------------------------------------------
    cb = protocol.counterbalance
    if cb is not None:
        v = cb.variable
        if v not in variables:
            out.append(_p(("counterbalance", "variable"), f"unknown variable '{v}'", did_you_mean(v, names)))
        elif variables[v].between:
            out.append(_p(("counterbalance", "variable"),
                          f"'{v}' is between-subject: each participant has one level, there is no order to balance",
                          "counterbalance a within-subject variable"))
        else:
            crossed_somewhere = any(
                ok and v in (ph.cross if ph.cross is not None else within) and len(
                    ph.levels.get(v, variables[v].levels)) > 1
                for ph, ok in zip(protocol.phases, phase_ok)
            )
            if cb.scheme != "none" and not crossed_somewhere and all(phase_ok):
                out.append(_p(("counterbalance", "variable"),
                              f"no phase crosses '{v}' with more than one level, so its order cannot be balanced",
                              f"cross '{v}' in a phase, or remove counterbalance"))
            L = len(variables[v].levels)
            if cb.scheme == "latin_square" and L > 1:
                rows = counterbalance_rows("latin_square", L)
                step = rows * groups
                if n % step:
                    lo = (n // step) * step
                    allowed = [x for x in (lo, lo + step) if x > 0]
                    per = f" ({rows} orders x {groups} between-subject groups)" if groups > 1 else ""
                    out.append(_p(n_path,
                                  f"a balanced Latin square of {L} levels needs a multiple of {step} participants"
                                  f"{per}; there are {n}",
                                  "use " + " or ".join(str(x) for x in allowed) + " participants"
                                  + ("" if L % 2 == 0 else f" (odd {L} levels use the doubled Williams square)")))

    # -- blinding --------------------------------------------------------------
    bl = protocol.blinding
    if bl is not None:
        ok_vars = []
        for j, v in enumerate(bl.variables):
            if v not in variables:
                out.append(_p(("blinding", "variables", j), f"unknown variable '{v}'", did_you_mean(v, names)))
            else:
                ok_vars.append(v)
        if isinstance(bl.codes, dict):
            all_levels = {lv for v in ok_vars for lv in level_text[v]}
            for key, code in bl.codes.items():
                if key not in all_levels:
                    out.append(_p(("blinding", "codes", key), f"'{key}' is not a level of a blinded variable",
                                  did_you_mean(key, all_levels)))
                if code in all_levels:
                    out.append(_p(("blinding", "codes", key),
                                  f"code '{code}' is a level name: it would unblind the participant",
                                  "use codes that are not level names, or codes: auto"))
            for v in ok_vars:
                missing = [lv for lv in level_text[v] if lv not in bl.codes]
                if missing:
                    out.append(_p(("blinding", "codes"), f"no code for level(s) {missing} of '{v}'",
                                  "give every level of a blinded variable a code"))
                given = [bl.codes[lv] for lv in level_text[v] if lv in bl.codes]
                if len(set(given)) != len(given):
                    out.append(_p(("blinding", "codes"), f"two levels of '{v}' share a code",
                                  "codes must be distinct, or the blinding tells nothing apart"))

    # -- questionnaires --------------------------------------------------------
    phase_names = [ph.name for ph in protocol.phases]
    qnames: set[str] = set()
    for i, q in enumerate(protocol.questionnaires):
        if q.name in qnames:
            out.append(_p(("questionnaires", i, "name"), f"duplicate questionnaire name '{q.name}'"))
        qnames.add(q.name)
        if q.when == "end_of_phase":
            if q.phase is None:
                out.append(_p(("questionnaires", i), "when: end_of_phase needs 'phase'",
                              "name the phase: " + ", ".join(phase_names)))
            elif q.phase not in phase_names:
                out.append(_p(("questionnaires", i, "phase"), f"unknown phase '{q.phase}'",
                              did_you_mean(q.phase, phase_names)))
        elif q.phase is not None:
            out.append(_p(("questionnaires", i, "phase"),
                          f"'phase' applies only to when: end_of_phase (here: {q.when})",
                          "remove phase, or set when: end_of_phase"))
        ids: set[str] = set()
        for j, item in enumerate(q.items):
            if item.id in ids:
                out.append(_p(("questionnaires", i, "items", j, "id"), f"duplicate item id '{item.id}'"))
            ids.add(item.id)
            if item.anchors is not None and item.type in ("likert", "bipolar") and len(item.anchors) != 2:
                out.append(_p(("questionnaires", i, "items", j, "anchors"), "anchors are the two ends of the scale",
                              "give exactly two anchors"))

    # -- size ------------------------------------------------------------------
    if all(phase_ok):
        total = n * sum(trials_per_participant(protocol, i)[0] for i in range(len(protocol.phases)))
        if total > MAX_TRIALS:
            out.append(_p(("phases",), f"the schedule would have {total} trials (limit {MAX_TRIALS})",
                          "check repetitions, levels and participants"))
    return out


def _base(protocol: Protocol, index: int) -> tuple[int, int]:
    phase = protocol.phases[index]
    crossed, used = phase_levels(protocol, index)
    cells = prod(len(used[v]) for v in crossed if v in used) if crossed else 1
    return cells, cells * phase.repetitions
