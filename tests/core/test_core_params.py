import math

import pytest

from mavfc.params import Param, ParamRegistry, axis_params


def _reg() -> ParamRegistry:
    r = ParamRegistry()
    r.declare([Param("B_GAIN", 1.0, 0.0, 5.0), Param("A_MODE", 2, 0, 3, "int")])
    return r


def test_stable_sorted_indices_and_types():
    r = _reg()
    assert r.names() == ["A_MODE", "B_GAIN"]
    assert r.index("B_GAIN") == 1
    assert isinstance(r.get("A_MODE"), int)


@pytest.mark.parametrize("value", [math.nan, math.inf, 6.0, -1.0, "abc"])
def test_bad_values_refused_and_old_value_kept(value):
    r = _reg()
    res = r.set("B_GAIN", value)
    assert not res.ok and res.reason
    assert r.get("B_GAIN") == 1.0 and res.value == 1.0


def test_int_param_refuses_fraction_and_unknown_name():
    r = _reg()
    assert not r.set("A_MODE", 1.5).ok
    assert not r.set("NOPE", 1.0).ok


def test_change_notifies_once_and_persists_atomically(tmp_path):
    r = _reg()
    seen = []
    r.on_change(lambda n, v: seen.append((n, v)))
    r.autosave_path = tmp_path / "params.txt"
    assert r.set("B_GAIN", 2.5).ok
    assert r.set("B_GAIN", 2.5).ok  # unchanged: no second notification
    assert seen == [("B_GAIN", 2.5)]
    r2 = _reg()
    assert r2.load(tmp_path / "params.txt") == []
    assert r2.get("B_GAIN") == 2.5


def test_a_value_that_cannot_be_saved_is_refused_and_nothing_changes(tmp_path):
    """A read-only or full card: the change is refused (the reason says why), the old value stays,
    nobody is notified, so no PARAM_VALUE promises what a reboot would lose. The same for a batch."""
    r = _reg()
    seen = []
    r.on_change(lambda n, v: seen.append((n, v)))
    (tmp_path / "blocker").write_text("")
    r.autosave_path = tmp_path / "blocker" / "params.txt"  # its directory is a file: the save fails
    res = r.set("B_GAIN", 2.5)
    assert not res.ok and res.value == 1.0 and "not saved" in res.reason
    assert r.get("B_GAIN") == 1.0 and seen == []
    many = r.set_many({"B_GAIN": 3.0, "A_MODE": 1, "NOPE": 1.0})
    assert [m.ok for m in many] == [False, False, False] and "not saved" in many[0].reason
    assert (r.get("B_GAIN"), r.get("A_MODE")) == (1.0, 2) and seen == []
    r.autosave_path = tmp_path / "params.txt"  # writable again
    assert r.set("B_GAIN", 2.5).ok and seen == [("B_GAIN", 2.5)]


def test_load_skips_garbage_lines(tmp_path):
    p = tmp_path / "p.txt"
    p.write_text("B_GAIN 9\nA_MODE 1\nJUNK\nUNKNOWN 3\n")
    r = _reg()
    problems = r.load(p)
    assert len(problems) == 3 and r.get("A_MODE") == 1 and r.get("B_GAIN") == 1.0


def test_names_limited_to_16_chars_and_axis_template():
    with pytest.raises(ValueError):
        Param("THIS_NAME_IS_TOO_LONG", 0.0)
    ps = axis_params("MC_", {"ROLLRATE": {"P": 0.1, "I": 0.2}}, unit="", what="x")
    assert [p.name for p in ps] == ["MC_ROLLRATE_P", "MC_ROLLRATE_I"]


def test_param_file_is_durable_and_a_truncated_one_falls_back(tmp_path):  # type: ignore[no-untyped-def]
    from mavfc.params import Param, ParamRegistry

    def reg():  # type: ignore[no-untyped-def]
        r = ParamRegistry()
        r.declare([Param("A_ONE", 1.0, 0.0, 10.0), Param("B_TWO", 2.0, 0.0, 10.0)])
        return r

    path = tmp_path / "params.txt"
    r = reg()
    r.set("A_ONE", 3.0)
    r.save(path)
    r.set("B_TWO", 4.0)
    r.save(path)  # the first file is now params.txt.bak
    text = path.read_text()
    assert text.splitlines()[-1].startswith("# end 2 ")
    path.write_text(text[:-12])  # truncated: end line cut
    r2 = reg()
    problems = r2.load(path)
    assert problems and "last good copy" in problems[0]
    assert (r2.get("A_ONE"), r2.get("B_TWO")) == (3.0, 2.0)  # the .bak values, not a half file
    path.write_text(text.replace("4.0", "5.0"))  # damaged: checksum mismatch
    r3 = reg()
    assert "checksum" in r3.load(path)[0] and r3.get("B_TWO") == 2.0
    legacy = tmp_path / "old.txt"
    legacy.write_text("# mavfc parameters: NAME<TAB>VALUE\nA_ONE\t7.0\n")  # before the end line
    r4 = reg()
    assert r4.load(legacy) == [] and r4.get("A_ONE") == 7.0
