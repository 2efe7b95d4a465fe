"""Loading and validating scenario files: the same files, and the same refusals, as `tacit check`."""

import os
import shutil
import subprocess

import pytest

import tacit
from conftest import A5, B1, ROOT, SCENARIOS


def test_loads_a5_with_its_sim_table():
    sc = tacit.load(A5)
    assert sc.kind == "mobile"
    assert sc.name == "a5-closed-loop-backward-pos-1khz"
    assert sc.control_rate_hz == 1000.0
    assert sc.duration_s == 40.0
    assert sc.steps == 40000
    assert not sc.has_faults


def test_every_shipped_file_loads_with_its_kind():
    files = sorted(SCENARIOS.rglob("*.toml"))
    assert len(files) >= 20
    kinds = {tacit.load(f).kind for f in files}
    assert kinds == {
        "mobile",
        "manipulator-1d",
        "manipulator-1d-team",
        "manipulator-planar",
        "manipulator-spatial",
        "manipulator-planar-team",
    }


def test_params_are_the_files_tables():
    sc = tacit.load(A5)
    f = sc.follower_params
    assert f["force_desired_n"] == 10.0 and f["k_f_mps"] == 0.5 and len(f) == 14
    leader = sc.leader_params
    assert leader["law"] == "closed-loop"
    assert list(leader["eigenvalues_per_s"]) == [-0.5, -0.5, -0.5]
    # A team file has a table per follower, and no controller class here.
    with pytest.raises(ValueError, match="follower_params"):
        tacit.load(SCENARIOS / "manipulator" / "b4-three-robots-1d.toml").follower_params
    with pytest.raises(ValueError, match="initial_joints"):
        sc.initial_joints


def test_check_gives_the_ok_line():
    assert tacit.check(A5) == f"{A5}: ok (a5-closed-loop-backward-pos-1khz, 40000 ticks)"


def broken(tmp_path, old, new):
    """A5 with `old` replaced by `new`."""
    text = A5.read_text()
    assert old in text
    p = tmp_path / "broken.toml"
    p.write_text(text.replace(old, new))
    return p


def test_a_bad_parameter_names_its_key(tmp_path):
    p = broken(tmp_path, "force_max_n = 50.0", "force_max_n = 5.0")
    with pytest.raises(tacit.ScenarioError) as e:
        tacit.load(p)
    assert str(e.value).startswith(f"{p}: ")
    assert "force_max_n" in str(e.value)
    assert e.value.path == str(p)
    assert e.value.key is not None and "force_max_n" in e.value.key
    # The same refusal from check and run.
    with pytest.raises(tacit.ScenarioError, match="force_max_n"):
        tacit.check(p)
    with pytest.raises(tacit.ScenarioError, match="force_max_n"):
        tacit.run(p)


def test_a_syntax_error_and_a_missing_file(tmp_path):
    p = broken(tmp_path, "[follower]", "[follower")
    with pytest.raises(tacit.ScenarioError, match=str(p)):
        tacit.load(p)
    # A path that is neither a file nor a shipped name, refused as `tacit run` refuses it.
    with pytest.raises(tacit.ScenarioError, match="no such file, and no shipped scenario of that name"):
        tacit.load(tmp_path / "nothing-here.toml")


def test_an_unknown_key_is_refused(tmp_path):
    p = broken(tmp_path, "k_f_mps = 0.5", "k_f_mps = 0.5\nk_f_mpss = 0.5")
    with pytest.raises(tacit.ScenarioError, match="k_f_mpss") as e:
        tacit.load(p)
    assert e.value.key == "follower.k_f_mpss"


def test_byte_damage_needs_a_byte_link(tmp_path):
    p = tmp_path / "damaged.toml"
    p.write_text(A5.read_text() + "\n[faults]\nseed = 1\n[faults.follower]\nbit_flip_per_byte = 0.001\n")
    assert tacit.load(p).has_faults
    with pytest.raises(tacit.ScenarioError, match="byte damage needs a byte link"):
        tacit.check(p)
    assert tacit.check(p, link="bytes").endswith("ok (a5-closed-loop-backward-pos-1khz, 40000 ticks)")
    with pytest.raises(ValueError, match="inproc"):
        tacit.check(p, link="radio")


def tacit_binary():
    """The `tacit` binary of this checkout, if built ($TACIT_BIN, else target/release/tacit, else PATH)."""
    for c in [os.environ.get("TACIT_BIN"), ROOT / "target" / "release" / "tacit", shutil.which("tacit")]:
        if c and os.path.exists(c):
            return str(c)
    return None


@pytest.mark.skipif(tacit_binary() is None, reason="the tacit binary is not built")
@pytest.mark.parametrize(
    "old,new",
    [
        ("force_max_n = 50.0", "force_max_n = 5.0"),
        ("[follower]", "[follower"),
        ('law = "closed-loop"', 'law = "closed-looop"'),
        ("duration_s = 40.0", "duration_s = -1.0"),
    ],
)
def test_the_message_is_the_one_tacit_check_prints(tmp_path, old, new):
    p = broken(tmp_path, old, new)
    out = subprocess.run([tacit_binary(), "check", str(p)], capture_output=True, text=True)
    assert out.returncode != 0
    with pytest.raises(tacit.ScenarioError) as e:
        tacit.check(p)
    assert out.stdout.strip() == str(e.value)


@pytest.mark.skipif(tacit_binary() is None, reason="the tacit binary is not built")
def test_the_ok_line_is_the_one_tacit_check_prints():
    for f in [A5, B1]:
        out = subprocess.run([tacit_binary(), "check", str(f)], capture_output=True, text=True, check=True)
        assert out.stdout.strip() == tacit.check(f)


def test_a_b6_file_loads_and_runs():
    """B6 (three arms) through the package as `tacit run` runs it; its controllers are not exposed."""
    sc = tacit.load(ROOT / "scenarios/manipulator/b6-three-arms-planar.toml")
    assert sc.kind == "manipulator-planar-team"
    assert sc.steps == 12000
    run = tacit.run(sc, duration_s=0.2)
    assert run.summary["steps"] == 200, run.summary
    assert len(run.trace["t"]) == 200  # one row per tick (t = 0 … 0.199 s)
    assert run.status == "ok"
    with pytest.raises(ValueError, match="one per follower"):
        sc.follower_params
