"""trace.mcap read back with an independent reader (PyPI's `mcap`), channel by channel against trace.csv.

Runs `tacit run --mcap` on short, thinned runs, then checks that every channel has a valid JSON
Schema, one message per trace.csv row at the row's time, the column channels carry the CSV's values
exactly, and the poses and the scene put the robots and the object where the CSV says.

The binary: $TACIT_BIN, else target/release/tacit (`cargo build --release -p tacit-sim`).
"""

import csv
import json
import math
import os
import subprocess

import jsonschema
import pytest
from mcap.reader import make_reader

from tacit_binary import ROOT, tacit_bin


def run(tmp_path, scenario, every):
    exe = tacit_bin()
    if not exe.exists():
        pytest.fail(f"no tacit binary at {exe}: run `cargo build --release -p tacit-sim` or set TACIT_BIN")
    out = tmp_path / "out"
    cmd = [str(exe), "run", str(ROOT / scenario), "--mcap", "--no-plots", "--trace-every", str(every), "--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    return out


def read_csv(path):
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        rows = [[float(v) for v in row] for row in r]
    return header, rows


def read_mcap(path):
    """{topic: (channel, schema, [(log_time, publish_time, sequence, decoded JSON)])}."""
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "no summary section"
        for ch in summary.channels.values():
            out[ch.topic] = (ch, summary.schemas.get(ch.schema_id), [])
        for schema, ch, msg in reader.iter_messages(log_time_order=True):
            out[ch.topic][2].append((msg.log_time, msg.publish_time, msg.sequence, json.loads(msg.data)))
        counts = summary.statistics.channel_message_counts
        for ch in summary.channels.values():
            assert counts[ch.id] == len(out[ch.topic][2]), ch.topic
    return out


def same(csv_value, json_value):
    if json_value is None:
        return math.isnan(csv_value)
    return csv_value == json_value


def yaw(q):
    return math.atan2(2 * (q["w"] * q["z"] + q["x"] * q["y"]), 1 - 2 * (q["y"] ** 2 + q["z"] ** 2))


def angle_diff(a, b):
    return abs(math.remainder(a - b, 2 * math.pi))


def check_common(out):
    """Everything every kind must satisfy; returns (header, rows, channels, column channel topics)."""
    header, rows = read_csv(out / "trace.csv")
    assert len(rows) > 10
    sidecar = json.loads((out / "trace.columns.json").read_text())
    assert [c["name"] for c in sidecar["columns"]] == header
    assert all(c["unit"] and c["meaning"] for c in sidecar["columns"])
    chans = read_mcap(out / "trace.mcap")
    assert chans, "trace.mcap has no channel"
    times = [round(row[0] * 1e9) for row in rows]
    column_topics = []
    covered = set()
    for topic, (ch, schema, msgs) in chans.items():
        assert schema is not None, f"{topic} has no schema"
        assert schema.encoding == "jsonschema" and ch.message_encoding == "json", topic
        doc = json.loads(schema.data)
        jsonschema.validators.validator_for(doc).check_schema(doc)
        assert doc.get("title") == schema.name, topic
        validator = jsonschema.validators.validator_for(doc)(doc)
        assert len(msgs) == len(rows), f"{topic}: {len(msgs)} messages for {len(rows)} rows"
        assert [m[0] for m in msgs] == times, f"{topic}: log times differ from trace.csv's t"
        assert all(m[0] == m[1] for m in msgs), f"{topic}: publish time differs from log time"
        assert [m[2] for m in msgs] == list(range(1, len(rows) + 1)), topic
        for _, _, _, data in msgs:
            validator.validate(data)
        fields = set(doc["properties"])
        if fields <= set(header):
            column_topics.append(topic)
            covered |= fields
            idx = [header.index(k) for k in doc["properties"]]
            for row, (_, _, _, data) in zip(rows, msgs):
                assert set(data) == fields, topic
                for k in idx:
                    assert same(row[k], data[header[k]]), f"{topic} {header[k]} at t = {row[0]}: {row[k]} vs {data[header[k]]}"
    assert covered == set(header), f"columns in no channel: {set(header) - covered}"
    return header, rows, chans, column_topics


def test_a5_mobile(tmp_path):
    out = run(tmp_path, "scenarios/mobile/a5-closed-loop-backward-pos.toml", 2000)
    header, rows, chans, column_topics = check_common(out)
    assert {"/state", "/forces", "/funnels", "/commands", "/status"} <= set(column_topics)
    col = {n: k for k, n in enumerate(header)}
    assert chans["/tf"][1].name == "foxglove.FrameTransforms"
    assert chans["/scene"][1].name == "foxglove.SceneUpdate"
    assert chans["/leader/pose"][1].name == "foxglove.PoseInFrame"
    for row, tf, lp, fp, scene, bounds in zip(
        rows, *(chans[t][2] for t in ["/tf", "/leader/pose", "/follower/pose", "/scene", "/funnels/bounds"])
    ):
        v = lambda n: row[col[n]]
        frames = {t["child_frame_id"]: t for t in tf[3]["transforms"]}
        assert set(frames) == {"leader", "follower", "bar"}
        for robot, s, pose in [("leader", "l", lp[3]), ("follower", "f", fp[3])]:
            for p, q in [(frames[robot]["translation"], frames[robot]["rotation"]), (pose["pose"]["position"], pose["pose"]["orientation"])]:
                assert (p["x"], p["y"]) == (v(f"x_{s}"), v(f"y_{s}"))
                assert angle_diff(yaw(q), v(f"theta_{s}")) < 1e-9
        bar = frames["bar"]
        assert abs(bar["translation"]["x"] - (v("x_l") + v("x_f")) / 2) < 1e-12
        assert angle_diff(yaw(bar["rotation"]), v("theta")) < 1e-9
        ents = {e["id"]: e for e in scene[3]["entities"]}
        assert ents["bar"]["cubes"][0]["size"]["x"] == v("L")
        cube = ents["leader"]["cubes"][0]["pose"]["position"]
        assert (cube["x"], cube["y"]) == (v("x_l"), v("y_l"))
        b = bounds[3]
        assert abs(b["F_upper"] - b["F_lower"] - v("rho_f")) < 1e-9 and b["T_upper"] == v("rho_tau") == -b["T_lower"]


def test_b2_arms(tmp_path):
    out = run(tmp_path, "scenarios/manipulator/b2-planar-transport.toml", 50)
    header, rows, chans, column_topics = check_common(out)
    assert {"/object", "/estimation", "/forces", "/commands", "/status"} <= set(column_topics)
    col = {n: k for k, n in enumerate(header)}
    assert {"/tf", "/scene", "/object/pose", "/leader/hand", "/follower/base"} <= set(chans)
    # The hands hold the bar 0.5 m either side of its centre (the scenario's grasps): where the
    # kinematics put them must agree with the object pose of trace.csv.
    for row, tf, obj, lh, fh in zip(rows, *(chans[t][2] for t in ["/tf", "/object/pose", "/leader/hand", "/follower/hand"])):
        x, y, rz = row[col["p_o_x"]], row[col["p_o_y"]], row[col["p_o_rz"]]
        frames = {t["child_frame_id"]: t for t in tf[3]["transforms"]}
        assert set(frames) == {"object", "leader_base", "leader_hand", "follower_base", "follower_hand"}
        for p, q in [(frames["object"]["translation"], frames["object"]["rotation"]), (obj[3]["pose"]["position"], obj[3]["pose"]["orientation"])]:
            assert (p["x"], p["y"]) == (x, y)
            assert angle_diff(yaw(q), rz) < 1e-9
        for msg, offset in [(lh, 0.5), (fh, -0.5)]:
            h = msg[3]["pose"]["position"]
            assert math.hypot(h["x"] - (x + offset * math.cos(rz)), h["y"] - (y + offset * math.sin(rz))) < 1e-3


def test_b1_signals(tmp_path):
    out = run(tmp_path, "scenarios/manipulator/b1-sinusoid-1d.toml", 20)
    header, rows, chans, column_topics = check_common(out)
    assert set(column_topics) == set(chans)


def quat_of_rotation_vector(rx, ry, rz):
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle == 0:
        return (0.0, 0.0, 0.0, 1.0)
    s = math.sin(angle / 2) / angle
    return (rx * s, ry * s, rz * s, math.cos(angle / 2))


def test_b3_spatial_object_pose(tmp_path):
    out = run(tmp_path, "scenarios/manipulator/b3-spatial-transport.toml", 100)
    header, rows, chans, _ = check_common(out)
    col = {n: k for k, n in enumerate(header)}
    for row, obj in zip(rows, chans["/object/pose"][2]):
        p, q = obj[3]["pose"]["position"], obj[3]["pose"]["orientation"]
        assert (p["x"], p["y"], p["z"]) == tuple(row[col[f"p_o_{a}"]] for a in "xyz")
        want = quat_of_rotation_vector(*(row[col[f"p_o_r{a}"]] for a in "xyz"))
        # q and −q are the same rotation.
        dot = abs(sum(a * b for a, b in zip(want, (q["x"], q["y"], q["z"], q["w"]))))
        assert abs(dot - 1) < 1e-9


def test_b4_team_signals(tmp_path):
    out = run(tmp_path, "scenarios/manipulator/b4-three-robots-1d.toml", 50)
    header, rows, chans, column_topics = check_common(out)
    assert {"p_df2", "status_f2"} <= set(header)
    assert set(column_topics) == set(chans)
