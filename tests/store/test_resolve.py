"""StoreReader.resolve: a typo'd run id gets the near match; an unrelated word gets no suggestion."""

import pytest

from softlab.engine.documents import doc
from softlab.errors import SoftlabError
from softlab.store import open_store, read_store

IDS = ("ch4_characterization-20261218-015351-fd81dd", "ch5_workspace-20261218-020000-0a1b2c")


@pytest.fixture
def store(tmp_path):
    st = open_store(tmp_path / "s.sqlite")
    for rid in IDS:
        st.write(doc("run-start", rid, 0.0, protocol_name=rid.split("-")[0], protocol_text="format: 1\n",
                     protocol_hash="x", versions={"softlab": "0"}, backend="sim", seed=1, schedule=[],
                     participants=[]))
    st.close()
    return tmp_path / "s.sqlite"


@pytest.mark.parametrize("word", ["nope", "zzzz", "results", "run-1"])
def test_unrelated_word_gets_no_suggested_run(store, word):
    with read_store(store) as r, pytest.raises(SoftlabError) as e:
        r.resolve(word)
    assert "did you mean" not in (e.value.hint or "")
    assert "softlab runs" in e.value.hint


@pytest.mark.parametrize("typo, meant", [
    ("ch4_charcterization-20261218", IDS[0]),     # a letter left out of the beginning
    ("ch5_workspace-20261218-020000-0a1b2d", IDS[1]),  # the last digit wrong
    ("0a1b2d", IDS[1]),                           # the id's short tail, mistyped
])
def test_typo_gets_the_near_match(store, typo, meant):
    with read_store(store) as r, pytest.raises(SoftlabError) as e:
        r.resolve(typo)
    assert f"did you mean '{meant}'" in e.value.hint
