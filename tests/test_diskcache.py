"""The result cache on disk (avtest.diskcache) and its use by the arena's satisfiability check:
answers read back equal answers computed, a broken entry is recomputed, a different question
or arena never meets an old answer, and the cache can be turned off."""

from __future__ import annotations

from pathlib import Path

from avtest.contracts.arena import Arena, Enum
from avtest.diskcache import DiskCache, remember


def _arena(dynamics: tuple[str, ...] = ()) -> Arena:
    return Arena(
        variables={"s": Enum(("a", "b", "c"))},
        definitions={"at_b": "s = b"},
        dynamics=dynamics,
        name="three",
    )


def _entries(root: Path) -> list[Path]:
    return sorted(root.rglob("*.json"))


def test_answers_come_back_from_disk_equal(tmp_path, monkeypatch):
    monkeypatch.setenv("AVTEST_CACHE_DIR", str(tmp_path))
    questions = ["F at_b", "G s = a & F at_b", "G(s = a -> X s = b) & G(s = b -> X s = c) & F at_b"]
    computed = [_arena().satisfiable(q) for q in questions]
    assert len(_entries(tmp_path)) == len(questions)
    read = [_arena().satisfiable(q) for q in questions]  # new arenas: from disk
    assert read == computed
    assert [v.holds for v in read] == [True, False, True]
    assert read[0].lasso is not None and read[1].lasso is None


def test_a_broken_entry_is_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv("AVTEST_CACHE_DIR", str(tmp_path))
    first = _arena().satisfiable("F at_b")
    (entry,) = _entries(tmp_path)
    entry.write_text("{not json")
    assert _arena().satisfiable("F at_b") == first
    entry.write_text('{"holds": "maybe"}')  # not a verdict
    assert _arena().satisfiable("F at_b") == first


def test_other_arenas_and_questions_have_other_keys(tmp_path, monkeypatch):
    monkeypatch.setenv("AVTEST_CACHE_DIR", str(tmp_path))
    assert _arena().satisfiable("F at_b")
    # the same text over an arena whose dynamics forbid b
    assert not _arena(("G s != b",)).satisfiable("F at_b")
    assert len(_entries(tmp_path)) == 2


def test_the_cache_can_be_off(tmp_path, monkeypatch):
    monkeypatch.setenv("AVTEST_CACHE_DIR", "off")
    assert _arena().satisfiable("F at_b")
    cache = DiskCache("satisfiable", "v")
    cache.put(cache.key(["q"]), {"holds": True})
    assert cache.get(cache.key(["q"])) is None
    monkeypatch.setenv("AVTEST_CACHE_DIR", str(tmp_path / "not" / "yet"))
    cache.put(cache.key(["q"]), [1, 2])
    assert cache.get(cache.key(["q"])) == [1, 2]
    assert cache.key(["q"]) != DiskCache("satisfiable", "w").key(["q"])


def test_remember_keeps_at_most_its_size_dropping_the_oldest():
    memo: dict = {}
    for i in range(5):
        assert remember(memo, i, str(i), 3) == str(i)
    assert memo == {2: "2", 3: "3", 4: "4"}
    remember(memo, 3, "three", 3)  # a key it has is replaced, nothing dropped
    assert memo == {2: "2", 3: "three", 4: "4"}
