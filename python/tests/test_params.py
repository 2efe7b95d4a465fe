"""Parameters as data: scenarios loaded by name, text, dict and overrides; read and set by dotted
key, each set validated by the loader; the shipped list; the run's defaults and its DataFrame."""

import json
import subprocess

import numpy as np
import pytest

import tacit
from conftest import A5, ROOT, SCENARIOS

A5_NAME = "a5-closed-loop-backward-pos-1khz"


def test_a_shipped_name_loads_the_shipped_file():
    by_path = tacit.load(A5)
    for name in [A5_NAME, A5_NAME + ".toml", "mobile/" + A5_NAME + ".toml"]:
        sc = tacit.load(name)
        assert sc.name == by_path.name and sc.to_toml() == by_path.to_toml()
        assert sc.path is not None and sc.path.name == A5.name
    with pytest.raises(tacit.ScenarioError, match="did you mean `a5-closed-loop-backward-pos"):
        tacit.load("a5-closed-loop-backward-pos-1kh")


def test_text_and_dict_load_as_the_file_does():
    tomllib = pytest.importorskip("tomllib")
    text = A5.read_text()
    by_text = tacit.load(text)
    assert by_text.path is None and by_text.name == A5_NAME and by_text.steps == 40000
    by_dict = tacit.load(tomllib.loads(text))
    assert by_dict.path is None and by_dict["follower.k_f_mps"] == 0.5 and by_dict.steps == 40000
    with pytest.raises(tacit.ScenarioError, match="unknown kind `manipulator-planr`"):
        tacit.load({"kind": "manipulator-planr"})


def test_overrides_apply_before_the_loader():
    sc = tacit.load(A5, overrides={"follower.k_f_mps": 0.3, "sim.duration_s": 2.0})
    assert sc["follower.k_f_mps"] == 0.3 and sc.follower_params["k_f_mps"] == pytest.approx(0.3)
    assert sc.duration_s == 2.0 and sc.steps == 2000
    assert sc.overrides == ["follower.k_f_mps=0.3", "sim.duration_s=2.0"]
    # The effective text keeps the file's comments and loads back to the same scenario.
    text = sc.to_toml()
    assert "k_f_mps = 0.3" in text and text.count("#") == A5.read_text().count("#")
    assert tacit.load(text)["follower.k_f_mps"] == 0.3


def test_the_old_dict_properties_are_read_only_views():
    sc = tacit.load(A5)
    with pytest.raises(TypeError, match=r"sc\['follower.k_f_mps'\] = 0.3"):
        sc.follower_params["k_f_mps"] = 0.3
    with pytest.raises(TypeError, match=r"sc\['leader.k_per_s'\]"):
        sc.leader_params["k_per_s"] = 1.0
    with pytest.raises(TypeError):
        sc["leader.eigenvalues_per_s"][0] = -1.0  # a tuple
    assert sc["follower.k_f_mps"] == 0.5
    # A view is a mapping the controllers take, and a plain copy is there to edit.
    assert dict(sc.follower_params) == sc.follower_params.to_dict()


def test_set_then_run_changes_the_run():
    sc = tacit.load(A5, overrides={"sim.duration_s": 2.0})
    before = tacit.run(sc)
    again = tacit.run(sc)
    assert np.array_equal(before.trace["L"], again.trace["L"])  # deterministic: a change is the set's
    sc["follower.k_f_mps"] = 0.3
    after = tacit.run(sc)
    assert after.summary["overrides"] == ["sim.duration_s=2.0", "follower.k_f_mps=0.3"]
    assert not np.allclose(before.trace["u_f"], after.trace["u_f"])
    assert np.array_equal(tacit.run(tacit.load(A5, overrides={"sim.duration_s": 2.0, "follower.k_f_mps": 0.3})).trace["u_f"], after.trace["u_f"])


def test_set_takes_a_dict_and_keywords_all_or_nothing():
    sc = tacit.load(A5)
    assert sc.set({"follower.k_f_mps": 0.4}, sim__duration_s=1.0) is sc
    assert sc["follower.k_f_mps"] == 0.4 and sc.duration_s == 1.0
    with pytest.raises(tacit.ScenarioError) as e:
        sc.set({"follower.k_f_mps": 0.2, "follower.force_max_n": -1.0})
    assert e.value.key == "follower.force_max_n"
    assert sc["follower.k_f_mps"] == 0.4  # nothing changed


@pytest.mark.parametrize(
    "key,value,reason",
    [
        ("follower.k_f_mps", -1.0, "must be > 0"),
        ("follower.k_f_mps", "fast", "invalid type: string"),
        ("leader.eigenvalues_per_s.7", -1.0, "has 3 elements"),
        ("sim.duration_s", 0.0, "must be > 0"),
    ],
)
def test_a_refused_value_names_its_key_and_changes_nothing(key, value, reason):
    sc = tacit.load(A5)
    before = sc.to_toml()
    with pytest.raises(tacit.ScenarioError) as e:
        sc[key] = value
    assert e.value.key == key and reason in e.value.reason, (e.value.key, e.value.reason)
    assert sc.to_toml() == before and sc.overrides == []


def test_an_unknown_key_is_named_with_the_nearest():
    sc = tacit.load(A5)
    with pytest.raises(tacit.ScenarioError) as e:
        sc["follower.k_f_mp"] = 0.3
    assert e.value.key == "follower.k_f_mp"
    assert "did you mean `follower.k_f_mps`" in str(e.value)
    with pytest.raises(KeyError, match="did you mean follower.k_f_mps"):
        sc["follower.k_f_mp"]
    with pytest.raises(tacit.ScenarioError) as e:
        tacit.load(A5, overrides={"folower.k_f_mps": 0.3})
    assert e.value.key == "folower"


def test_a_violated_assumption_is_named():
    with pytest.raises(tacit.ScenarioError) as e:
        tacit.load(A5, overrides={"follower.rho_f0_n": 1.0})
    assert e.value.key == "follower.rho_f0_n" and e.value.assumption == "2.1"
    assert e.value.reason.startswith("Assumption 2.1 violated")


def test_keys_and_values_by_dotted_key():
    sc = tacit.load(SCENARIOS / "mobile" / "a1-follower-manoeuvres.toml")
    keys = sc.keys()
    assert "follower.k_f_mps" in keys and "sim.control_rate_hz" in keys
    assert all(k in sc for k in keys) and "follower.nothing" not in sc
    turns = [k for k in keys if k.startswith("leader.turns.")]
    assert turns, keys  # an array of tables, indexed
    first = turns[0]
    sc[first] = sc[first]  # a set of the value there is accepted
    assert isinstance(sc["follower"], tacit.ReadOnly)


def test_the_shipped_list():
    shipped = tacit.list()
    names = [s.name for s in shipped]
    assert A5_NAME in names and len(names) == len(set(names))
    assert {s.kind for s in shipped} <= {"mobile", "manipulator-1d", "manipulator-1d-team", "manipulator-planar",
                                        "manipulator-spatial", "manipulator-planar-team"}
    for s in shipped:
        assert (SCENARIOS / s.path).is_file(), s
        sc = tacit.load(s.name)
        assert sc.kind == s.kind and sc.description == s.description
        # Every family loads from its text, and a set of a value it has goes through its loader.
        again = tacit.load(sc.to_toml(), overrides={"sim.duration_s": 0.5})
        assert again.kind == s.kind and again.path is None and again.duration_s == 0.5, s


def test_the_list_is_the_one_tacit_list_prints():
    from test_scenario import tacit_binary

    if tacit_binary() is None:
        pytest.skip("the tacit binary is not built")
    out = subprocess.run([tacit_binary(), "list"], capture_output=True, text=True, check=True)
    assert [line.split()[0] for line in out.stdout.splitlines()] == [s.name for s in tacit.list()]


def test_the_run_keeps_1000_rows_per_simulated_second_by_default():
    sc = tacit.load("a5-closed-loop-backward-pos")  # 20 kHz
    assert sc.control_rate_hz == 20000.0
    r = tacit.run(sc, duration_s=0.5)
    assert r.trace.rows == 501, r.trace.rows  # every 20th tick of 10 000, and the last
    assert np.allclose(np.diff(r.trace["t"][:-1]), 0.001)
    assert tacit.run(sc, duration_s=0.5, trace_every=1).trace.rows == 10000


def test_the_dataframe_is_indexed_by_t_with_integer_status_and_units():
    pytest.importorskip("pandas")
    df = tacit.run(A5, duration_s=0.2).trace.to_pandas()
    assert df.index.name == "t"
    assert df["status_l"].dtype == np.int64 and df["status_f"].dtype == np.int64
    assert df["F"].dtype == np.float64
    assert df.attrs["units"]["F"] == "N" and df.attrs["units"]["t"] == "s"
    assert df.attrs["kind"] == "mobile"
    assert (df["status_f"] // 65536).isin(tacit.MODES.values()).all()  # the mode, an integer


def test_the_output_folder_records_the_effective_scenario(tmp_path):
    sc = tacit.load(A5, overrides={"follower.k_f_mps": 0.3})
    r = tacit.run(sc, duration_s=0.5, out=tmp_path / "a5")
    summary = json.loads((tmp_path / "a5" / "summary.json").read_text())
    assert summary["overrides"] == ["follower.k_f_mps=0.3", "sim.duration_s=0.5"]
    assert summary["scenario_file"] == "scenario.toml"
    again = tacit.load(tmp_path / "a5" / "scenario.toml")
    assert again["follower.k_f_mps"] == 0.3 and again.duration_s == 0.5
    assert np.array_equal(tacit.run(again).trace["u_f"], r.trace["u_f"])
    # A run without overrides says so and writes no scenario.toml.
    tacit.run(A5, trace_every=1000, out=tmp_path / "plain")
    assert json.loads((tmp_path / "plain" / "summary.json").read_text())["overrides"] == []
    assert not (tmp_path / "plain" / "scenario.toml").exists()
