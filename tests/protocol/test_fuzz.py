"""Property-based fuzzing of the loader: whatever the input, the only exception is ProtocolError."""

import json

import yaml
from fakes_protocol import GOOD, fake_plugin_manager
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softlab.errors import ProtocolError
from softlab.protocol.loader import load_protocol
from softlab.protocol.schedule import expand
from softlab.protocol.yamlsrc import decode

PM = fake_plugin_manager()
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Words that steer random documents into the schema's corners.
KEYS = ["format", "name", "rig", "method", "plugin", "options", "variables", "levels", "between", "participants",
        "count", "ids", "phases", "repetitions", "order", "cross", "gate", "until", "k", "max_trials",
        "counterbalance", "variable", "scheme", "blinding", "codes", "questionnaires", "items", "devices",
        "backend", "streams", "rate_hz", "safety", "seed", "f_min", "f_max", "<<", "method"]
WORDS = ["fake_push", "fake_arm", "fake_ft", "EP", "SP", "latin_square", "alternating", "random", "auto", "sim",
         "real", "successes_in_row", "operator_ready", "likert", "P01", "test", "", "no", "~", "*a", "&a x"]
scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(allow_nan=True),
                    st.sampled_from(WORDS), st.text(max_size=12))
documents = st.recursive(
    scalars,
    lambda children: st.one_of(st.lists(children, max_size=5),
                               st.dictionaries(st.sampled_from(KEYS), children, max_size=6)),
    max_leaves=40,
)


def load(text, also=()):
    """Load fuzzed text: it loads, or every problem is located in the protocol (or in a file it names, ``also``)."""
    try:
        lp = load_protocol("fuzz.yaml", pm=PM, text=text)
    except ProtocolError as exc:
        assert exc.problems
        for p in exc.problems:
            assert p.message and p.where.file in ("fuzz.yaml", *also)
        return
    expand(lp.protocol)


@SETTINGS
@given(st.binary(max_size=400))
def test_random_bytes(raw):
    try:
        text = decode(raw, "fuzz.yaml")
    except ProtocolError:
        return
    load(text)


@SETTINGS
@given(documents)
def test_random_yaml_structures(doc):
    load(yaml.safe_dump(doc, allow_unicode=True))


@SETTINGS
@given(documents, st.sampled_from(KEYS))
def test_random_structures_inside_a_valid_protocol(sub, key):
    base = yaml.safe_load(GOOD)
    target = base
    for k in ("phases", 0) if key in ("repetitions", "order", "cross", "gate", "levels") else ():
        target = target[k]
    target[key] = sub
    load(yaml.safe_dump(base))


@SETTINGS
@given(st.integers(0, len(GOOD) - 1), st.integers(0, 20), st.text(max_size=6))
def test_random_edits_of_a_valid_protocol(pos, cut, insert):
    load(GOOD[:pos] + insert + GOOD[pos + cut:])


@SETTINGS
@given(st.text(max_size=300) | st.builds(lambda n, w: w * n, st.integers(100, 3000), st.sampled_from(["x", "d/", "../"])))
def test_random_rig_references(ref):
    start, end = GOOD.index("rig:\n"), GOOD.index("world:")
    # Hypothesis also draws string constants from the code (e.g. "pyproject.toml"): a reference to a real
    # file that is no rig is located in that file, which is right
    load(GOOD[:start] + "rig: " + json.dumps(ref) + "\n" + GOOD[end:], also=(ref,))


@SETTINGS
@given(st.text(max_size=200))
def test_random_file_paths(name):
    try:
        load_protocol(name or ".", pm=PM)
    except ProtocolError:
        pass
