"""The Python package against the CLI: the same inputs and seed give the same results, bit for
bit; arrays, trimesh-like objects, hands and errors. The CLI binary is found at $DINA_BIN (CI
sets it; tests that need it fail when DINA_REQUIRE_BIN=1 and it is absent, else skip, saying so).
"""

import json
import os
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import dina

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / "tests" / "demos" / "builtin_hand_on_can.toml"
RIGID = REPO / "tests" / "demos" / "builtin_mug_on_rack.toml"
DATA = REPO.parent / "shared" / "data"
FAST = {"rina.restarts": 2, "rina.iterations": 60, "dina.iterations": 40}
RIGID_FAST = {"rina.restarts": 2, "rina.iterations": 60}


def cli():
    b = os.environ.get("DINA_BIN")
    if b and Path(b).is_file():
        return b
    if os.environ.get("DINA_REQUIRE_BIN") == "1":
        pytest.fail(f"DINA_BIN={b!r} is not the dina binary, and DINA_REQUIRE_BIN=1")
    pytest.skip("the dina binary is not given (set DINA_BIN to compare with the CLI)")


def cli_run(tmp_path, *args):
    out = tmp_path / "cli.json"
    subprocess.run([cli(), "run", *map(str, args), "--output", str(out)], check=True, capture_output=True, cwd=REPO)
    return json.loads(out.read_text())


def comparable(report):
    """The report without what differs between two runs of the same analogy (timings, names)."""
    r = dict(report)
    for k in ("timings_ms", "demo", "target"):
        r.pop(k, None)
    return r


def test_run_equals_the_cli_bit_for_bit(tmp_path):
    # The README's example: the built-in demo on the built-in slim can's arrays.
    target = dina.builtin_mesh("slim_can")
    result = dina.run(dina.Demo.load(DEMO), *target)
    expected = cli_run(tmp_path, DEMO, "--target", "builtin:slim_can")
    assert result.report["anchor_transform"] == expected["anchor_transform"]
    assert comparable(result.report) == comparable(expected)
    assert result.scores["dina"]["f1"] > 0.5
    assert result.vertices.shape[1] == 3 and result.faces.max() < len(result.vertices)
    assert result.hand is not None and result.keypoints is not None


def write_ply(path, v, f):
    head = f"ply\nformat ascii 1.0\nelement vertex {len(v)}\nproperty double x\nproperty double y\nproperty double z\n"
    head += f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
    rows = [" ".join(repr(float(c)) for c in p) for p in v] + ["3 " + " ".join(str(int(i)) for i in t) for t in f]
    path.write_text(head + "\n".join(rows) + "\n")


def test_demo_from_arrays_equals_a_demo_file_of_the_same_meshes(tmp_path):
    # Arrays are checked and welded as mesh files are: the same meshes written as PLY files
    # and named by a demo file give the same analogy, bit for bit.
    rack, mug, tall = (dina.builtin_mesh(n) for n in ("rack", "mug", "tall_mug"))
    for name, (v, f) in [("rack", rack), ("mug", mug), ("tall", tall)]:
        write_ply(tmp_path / f"{name}.ply", v, f)
    import tomllib

    # The built-in rigid demo's placement: the mug hangs by its handle on a peg.
    a_t, s_t = np.eye(4), np.array(tomllib.loads(RIGID.read_text())["source"]["transform"])
    rows = lambda m: "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in r) + "]" for r in m) + "]"
    text = f'''[anchor]
mesh = "rack.ply"
transform = {rows(a_t)}
[source]
mesh = "mug.ply"
transform = {rows(s_t)}
[rina]
restarts = 2
iterations = 60
'''
    (tmp_path / "demo.toml").write_text(text)
    file_demo = dina.Demo.load(tmp_path / "demo.toml")
    array_demo = dina.Demo(rack, mug, anchor_transform=a_t, source_transform=s_t, settings=RIGID_FAST)
    assert array_demo.settings == file_demo.settings
    assert not array_demo.is_hand
    t = np.eye(4)
    t[:3, 3] = [0.2, -0.1, 0.05]
    a = dina.run(file_demo, str(tmp_path / "tall.ply"), target_transform=t)
    b = dina.run(array_demo, *tall, target_transform=t)
    assert comparable(a.report) == comparable(b.report)
    assert a.dina is None and a.hand is None
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)


class TrimeshLike:
    def __init__(self, v, f):
        self.vertices, self.faces = v, f


def test_trimesh_like_objects_and_thread_counts_give_the_same_result():
    demo = dina.Demo.load(DEMO).with_settings(FAST)
    v, f = dina.builtin_mesh("can")
    a = dina.run(demo, v, f, threads=1)
    b = dina.run(demo, TrimeshLike(v, f), threads=2)
    assert comparable(a.report) == comparable(b.report)
    np.testing.assert_array_equal(a.vertices, b.vertices)


def test_python_threads_run_analogies_in_parallel_with_the_same_results():
    demo = dina.Demo.load(DEMO).with_settings(FAST)
    v, f = dina.builtin_mesh("slim_can")
    alone = dina.run(demo, v, f, threads=1, seed=7)
    results = [None, None]

    def work(k):
        results[k] = dina.run(demo, v, f, threads=1, seed=7)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert comparable(r.report) == comparable(alone.report)


def test_interface_is_the_paper_itf():
    demo = dina.Demo.load(DEMO)
    i = dina.itf(demo)
    # The ITF is the set of anchor samples whose cells share a Voronoi face with a source sample.
    assert set(i.itf_indices.tolist()) == set(i.ibs_pairs[:, 0].tolist())
    np.testing.assert_array_equal(i.itf_points, i.anchor_samples[i.itf_indices])
    # d(p, O_s) is at most the distance to any sample of O_s, and it is where the closest point is.
    nearest_sample = np.min(np.linalg.norm(i.itf_points[:, None, :] - i.source_samples[None, :, :], axis=2), axis=1)
    assert np.all(i.itf_distances <= nearest_sample + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(i.itf_points - i.itf_closest, axis=1), i.itf_distances, atol=1e-12)
    assert i.ibs_triangles.max() < len(i.ibs_vertices)
    assert len(i) == dina.run(demo.with_settings(FAST), "builtin:slim_can", score="none").report["itf_size"]


def test_record_writes_a_recording_that_dina_replay_reproduces(tmp_path):
    demo = dina.Demo.load(DEMO).with_settings(FAST)
    rec = tmp_path / "py.rrd"
    r = dina.run(demo, *dina.builtin_mesh("slim_can"), record=rec, score="fast")
    assert rec.stat().st_size > 100_000
    out = subprocess.run([cli(), "replay", str(rec)], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "bit for bit" in out.stdout
    assert r.report["interrupted"] is False


def test_paper_preset_uses_every_itf_point():
    demo = dina.Demo.load(DEMO).with_settings({"rina.iterations": 20, "dina.iterations": 5})
    r = dina.run(demo, "builtin:slim_can", preset="paper", score="none")
    assert r.report["itf_used"] == r.report["itf_size"]


def test_skinned_hand_from_shared_data():
    hand = DATA / "hands" / "makehuman_right_hand.json"
    if not hand.is_file():
        if os.environ.get("DINA_REQUIRE_DATA") == "1":
            pytest.fail(f"{hand} is absent and DINA_REQUIRE_DATA=1")
        pytest.skip(f"{hand} is absent (../shared/data)")
    t = np.eye(4)
    t[:3, 3] = [0.0, -0.09, 0.0]
    demo = dina.Demo(dina.Hand.load(hand), "builtin:can", anchor_transform=t, pose={"index1_flex": 30}, settings=FAST)
    assert demo.is_hand
    r = dina.run(demo, "builtin:slim_can", score="fast")
    assert r.hand is not None and len(r.vertices) > 1000


def test_umetrack_hand_from_a_hot3d_profile():
    # HOT3D's calibrated UmeTrack hand (a left-hand model) as a right hand on the captured mouse.
    seq = DATA / "captured" / "hot3d" / "Quest3" / "P0002_273c2819"
    profile = seq / "umetrack_hand_user_profile.json"
    mouse = DATA / "captured" / "hot3d" / "object_library" / "265826671143948.glb"
    if not profile.is_file():
        if os.environ.get("DINA_REQUIRE_DATA") == "1":
            pytest.fail(f"{profile} is absent and DINA_REQUIRE_DATA=1")
        pytest.skip(f"{profile} is absent (../shared/data)")
    first = json.loads((seq / "umetrack_hand_pose_trajectory.jsonl").read_text().splitlines()[0])
    x = first["hand_poses"]["1"]["wrist_xform"]
    w, qx, qy, qz = x["q_wxyz"]
    t = np.eye(4)
    t[:3, :3] = [
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * w), 2 * (qx * qz + qy * w)],
        [2 * (qx * qy + qz * w), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * w)],
        [2 * (qx * qz - qy * w), 2 * (qy * qz + qx * w), 1 - 2 * (qx * qx + qy * qy)],
    ]
    t[:3, 3] = x["t_xyz"]
    import csv

    rows = [r for r in csv.DictReader(open(seq / "dynamic_objects.csv")) if r["object_uid"] == "265826671143948"]
    r0 = rows[0]
    ow, ox, oy, oz = (float(r0[k]) for k in ["q_wo_w", "q_wo_x", "q_wo_y", "q_wo_z"])
    o = np.eye(4)
    o[:3, :3] = [
        [1 - 2 * (oy * oy + oz * oz), 2 * (ox * oy - oz * ow), 2 * (ox * oz + oy * ow)],
        [2 * (ox * oy + oz * ow), 1 - 2 * (ox * ox + oz * oz), 2 * (oy * oz - ox * ow)],
        [2 * (ox * oz - oy * ow), 2 * (oy * oz + ox * ow), 1 - 2 * (ox * ox + oy * oy)],
    ]
    o[:3, 3] = [float(r0[k]) for k in ["t_wo_x[m]", "t_wo_y[m]", "t_wo_z[m]"]]
    hand = dina.Hand.load(profile, side="right")
    demo = dina.Demo(hand, str(mouse), anchor_transform=t, source_transform=o, settings=FAST)
    assert demo.is_hand
    r = dina.run(demo, str(mouse), score="fast")
    assert r.hand is not None and len(r.vertices) == 789


def test_errors_are_dina_errors_with_the_cli_messages(tmp_path):
    demo = dina.Demo.load(DEMO)
    v, f = dina.builtin_mesh("can")
    with pytest.raises(dina.DinaError, match=r"vertices must have shape \(n, 3\)"):
        dina.run(demo, v[:, :2], f)
    with pytest.raises(dina.DinaError, match="refers to vertex"):
        dina.run(demo, v, f + len(v))
    bad = v.copy()
    bad[3, 1] = np.nan
    with pytest.raises(dina.DinaError, match="not finite|non-finite|NaN"):
        dina.run(demo, bad, f)
    with pytest.raises(dina.DinaError, match="no such file"):
        dina.run(demo, str(tmp_path / "missing.obj"))
    with pytest.raises(dina.DinaError, match="no such file|cannot read the demo file"):
        dina.Demo.load(tmp_path / "missing.toml")
    with pytest.raises(dina.DinaError, match="restarts"):
        demo.with_settings({"rina.restartz": 3})
    with pytest.raises(dina.DinaError, match="variant"):
        dina.run(demo, v, f, variant="nonsense")
    with pytest.raises(dina.DinaError, match="4x4"):
        dina.run(demo, v, f, target_transform=np.eye(3))
    with pytest.raises(dina.DinaError, match="does not exist"):
        dina.run(demo, v, f, record=tmp_path / "no" / "x.rrd")
    for name, value in [("seed", -1), ("seed", 2**64), ("seed", 1.5), ("threads", -1), ("threads", True)]:
        with pytest.raises(dina.DinaError, match=f"{name} = "):
            dina.run(demo, v, f, **{name: value})
    with pytest.raises(dina.DinaError, match="pose"):
        dina.Demo("builtin:rack", "builtin:mug", pose={"index1_flex": 3})


def test_record_never_writes_over_an_input(tmp_path):
    # The recording is checked as `dina run --record` is: the target's file, the demo file and a
    # name of another kind are refused before any work, and each file is left as it was.
    v, f = dina.builtin_mesh("slim_can")
    target = tmp_path / "can.ply"
    write_ply(target, v, f)
    demo_file = tmp_path / "demo.toml"
    demo_file.write_text((REPO / "tests" / "demos" / "builtin_mug_on_rack.toml").read_text())
    demo = dina.Demo.load(demo_file)
    before = {p: p.read_bytes() for p in (target, demo_file)}
    for record, words in [(target, "target"), (demo_file, "demo file"), (tmp_path / "run.json", "ending in .rrd")]:
        with pytest.raises(dina.DinaError, match=words):
            dina.run(demo, str(target), record=record, score="none")
    assert {p: p.read_bytes() for p in before} == before
    assert not (tmp_path / "run.json").exists()
    # A demo made in memory has a name, not a file: a recording at that name is no input.
    import tomllib

    placed = tomllib.loads(demo_file.read_text())["source"]["transform"]
    rec = tmp_path / "mugrun.rrd"
    made = dina.Demo("builtin:rack", "builtin:mug", source_transform=np.array(placed), name=str(rec))
    for _ in range(2):
        dina.run(made, str(target), record=rec, score="none")
    assert rec.stat().st_size > 0


def test_mano_hand_from_a_stand_in_model_file(tmp_path):
    # A file of MANO_RIGHT.pkl's layout made of random numbers (tests/mano/make_fake_mano.py,
    # as the Rust MANO tests make it): Hand.load reads it, and the run reports MANO's parameters.
    import sys

    subprocess.run([sys.executable, str(REPO / "tests" / "mano" / "make_fake_mano.py"), str(tmp_path)], check=True)
    hand = dina.Hand.load(tmp_path / "MANO_RIGHT.pkl", pca_components=6, betas=[0.5, -0.3])
    ball = np.diag([0.3, 0.3, 0.3, 1.0])
    ball[:3, 3] = [0.03, 0.0, 0.05]
    demo = dina.Demo(hand, "builtin:ball", source_transform=ball, pose={"pca_0": 0.5},
                     settings={"interface.samples": 1500, "rina.restarts": 2, "rina.iterations": 10, "dina.iterations": 30})
    r = dina.run(demo, "builtin:ball", score="fast")
    assert r.hand["pose_space"] == "mano", r.hand
    assert sorted(r.dina["pose_degrees"]) == [f"pca_{k}" for k in range(6)]
    with pytest.raises(dina.DinaError, match="pca_components"):
        dina.run(dina.Demo(dina.Hand.load(tmp_path / "MANO_RIGHT.pkl", pca_components=99), "builtin:ball"), "builtin:ball")


def _eval_manifest(tmp_path):
    """Two pairs of the rigid demo on built-in targets, one variant with few restarts."""
    small = "rina.restarts=2,rina.iterations=10,interface.samples=1200"
    manifest = tmp_path / "m.toml"
    manifest.write_text(
        f'seeds = [0]\nvariants = ["rina@{small}"]\n'
        f'[[pair]]\ndemo = "{RIGID}"\ntarget = "builtin:tall_mug"\n'
        f'[[pair]]\ndemo = "{RIGID}"\ntarget = "builtin:mug"\nscale = 0.9\n'
    )
    return manifest


def test_eval_runs_a_manifest_and_resumes(tmp_path):
    manifest = _eval_manifest(tmp_path)
    first = dina.eval(manifest, tmp_path / "out", no_cache=True)
    assert (first["jobs_run"], first["jobs_done_before"], first["failed"]) == (2, 0, [])
    [row] = first["rows"]
    assert row["variant"].startswith("rina@")
    assert (row["pairs"], row["seeds"], row["runs"], row["failed"]) == (2, 1, 2, 0)
    assert row["f1"] is None or 0.0 <= row["f1"] <= 1.0
    assert row["ibs_difference"] is not None and row["ibs_difference"] >= 0.0
    assert (tmp_path / "out" / "table.md").read_text() == first["markdown"]
    assert len((tmp_path / "out" / "results.jsonl").read_text().splitlines()) == 2
    again = dina.eval(manifest, tmp_path / "out")
    assert (again["jobs_run"], again["jobs_done_before"]) == (0, 2)
    assert again["rows"] == first["rows"] and again["markdown"] == first["markdown"]
    with pytest.raises(dina.DinaError, match="give K/N"):
        dina.eval(manifest, tmp_path / "out", shard="3/2")
    with pytest.raises(dina.DinaError, match="cannot read the manifest"):
        dina.eval(tmp_path / "absent.toml", tmp_path / "out")


def test_eval_never_writes_over_its_manifest(tmp_path):
    # As `dina eval` refuses it: a manifest kept where the evaluation writes its table.
    out = tmp_path / "out"
    out.mkdir()
    manifest = out / "table.md"
    manifest.write_text(_eval_manifest(tmp_path).read_text())
    before = manifest.read_text()
    with pytest.raises(dina.DinaError, match="the manifest"):
        dina.eval(manifest, out)
    assert manifest.read_text() == before
    assert not (out / "results.jsonl").exists()


def test_eval_writes_the_table_the_cli_writes(tmp_path):
    manifest = _eval_manifest(tmp_path)
    dina.eval(manifest, tmp_path / "py")
    subprocess.run([cli(), "eval", str(manifest), "--out", str(tmp_path / "cli")], check=True, capture_output=True)
    for name in ["table.md", "table.csv"]:
        assert (tmp_path / "py" / name).read_text() == (tmp_path / "cli" / name).read_text(), name
