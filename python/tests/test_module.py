"""Tests of the testbed Python module (run by ctest as python.module; python/README.md).

Needs PYTHONPATH=build/python and TESTBED_BIN (the `testbed` executable), both set by
python/CMakeLists.txt.
"""
import json
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import testbed

TESTBED_BIN = os.environ.get("TESTBED_BIN", "testbed")


def run_cli(*args):
    return subprocess.run([TESTBED_BIN, *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """`testbed generate` of tiny_test, 2 scenes, seed 5, through the Kinect v1 model."""
    out = tmp_path_factory.mktemp("gen") / "data"
    r = run_cli("generate", "--preset", "tiny_test", "--scenes", "2", "--seed", "5",
                "--sensor", "kinect_v1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_generator_scene_equals_generate_scene_json(generated):
    gen = testbed.Generator("tiny_test", seed=5, sensor="kinect_v1")
    for i in range(2):
        on_disk = (generated / "test" / f"{i:06d}" / "scene.json").read_text()
        assert gen.scene(i).to_json().strip() == on_disk.strip(), f"scene {i}"
    assert gen.scene(0) != gen.scene(1)


def test_generator_frames_equal_generate_images(generated):
    gen = testbed.Generator("tiny_test", seed=5, sensor="kinect_v1")
    reader = testbed.BopReader(generated)
    for i in range(2):
        frames = gen.frames(i)
        bop = reader.load_scene("test", i)
        assert [f["im_id"] for f in frames] == bop.im_ids
        f = frames[0]
        # Noisy depth (the sensor's noise seed is generate's): PNG steps of 0.1 mm.
        disk_depth = reader.depth(bop, 0)
        assert f["depth"].shape == disk_depth.shape == (480, 640)
        assert np.max(np.abs(f["depth"] - disk_depth)) <= 0.5e-4 + 1e-6
        assert np.count_nonzero(f["depth"] > 0) > 1000
        np.testing.assert_array_equal(f["rgb"], reader.rgb(bop, 0))
        gts = bop.images[0]["gts"]
        np.testing.assert_allclose(f["visib_fract"], [g["visib_fract"] for g in gts], atol=1e-6)
        np.testing.assert_array_equal(f["obj_ids"], [g["obj_id"] for g in gts])
        for k, g in enumerate(gts):
            np.testing.assert_array_equal(f["masks_visib"][k], reader.mask_visib(bop, 0, g["gt_id"]))


def test_rig_with_occlusion_targeting_equals_generate(tmp_path):
    """kinect_rig_example: occlusion targeting (visib_fract) and two rig sensors, split per sensor."""
    out = tmp_path / "rig"
    r = run_cli("generate", "--preset", "kinect_rig_example", "--scenes", "1", "--seed", "3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    gen = testbed.Generator("kinect_rig_example", seed=3)
    frames = gen.frames(0)
    assert [(f["split"], f["im_id"]) for f in frames] == [
        ("test_depth", 0), ("test_rgb", 0), ("test_depth", 1), ("test_rgb", 1)]
    reader = testbed.BopReader(out)
    for split in ("test_depth", "test_rgb"):
        assert gen.scene(0).to_json().strip() == (out / split / "000000" / "scene.json").read_text().strip()
        bop = reader.load_scene(split, 0)
        for f in (f for f in frames if f["split"] == split):
            assert np.max(np.abs(f["depth"] - reader.depth(bop, f["im_id"]))) <= 0.5e-4 + 1e-6
            np.testing.assert_array_equal(f["rgb"], reader.rgb(bop, f["im_id"]))


def test_render_returns_every_layer_without_copies():
    gen = testbed.Generator("tiny_test", seed=3)
    scene = gen.scene(0)
    r = testbed.Renderer()
    r.set_scene(scene)
    f = r.capture(scene.cameras[0], sensor="kinect_v1")
    h, w = f["depth"].shape
    assert f["rgb"].shape == (h, w, 3) and f["rgb"].dtype == np.uint8
    assert f["depth"].dtype == np.float32 and f["depth_exact"].dtype == np.float32
    assert f["instance_ids"].dtype == np.uint16
    assert f["normals"].shape == (h, w, 3) and f["object_coords"].shape == (h, w, 3)
    assert f["invalid_reason"].dtype == np.uint8
    assert f["cam_from_obj"].shape == (len(scene.instances), 4, 4)
    # Views of the C++ frame's memory: not owning, read-only.
    for key in ("rgb", "depth", "depth_exact", "instance_ids", "normals", "object_coords", "invalid_reason"):
        assert not f[key].flags.owndata and not f[key].flags.writeable, key
    # Consistency of the layers: visible masks are the instance-id image's pixels with depth.
    for k in range(len(scene.instances)):
        ids_k = (f["instance_ids"] == k + 1) & (f["depth_exact"] > 0)
        assert np.array_equal(ids_k, f["masks_visib"][k] > 0) or f["px_counts"][k, 2] == np.count_nonzero(
            f["masks_visib"][k])
    names = testbed.depth_invalid_names()
    assert names[0] == "valid" and len(names) == 9
    assert np.all(f["invalid_reason"][f["depth"] > 0] == 0)
    assert np.all(f["invalid_reason"][f["depth"] == 0] > 0)
    # Unit normals where a surface was hit.
    hit = f["depth_exact"] > 0
    np.testing.assert_allclose(np.linalg.norm(f["normals"][hit], axis=1), 1.0, atol=1e-3)
    # The frame outlives the renderer and the dict (the arrays own a reference).
    depth = f["depth"]
    del f, r
    assert float(depth.max()) > 0


def test_bop_write_read_round_trip_and_scoring(tmp_path):
    gen = testbed.Generator("tiny_test", seed=11)
    writer = testbed.BopWriter(tmp_path / "ds", png_level=1, dataset_name="tiny")
    scene = gen.scene(0)
    writer.write_camera(scene.cameras[0])
    writer.write_models(sorted({i["obj_id"] for i in scene.instances}))
    frames = gen.frames(0)
    sw = writer.begin_scene("test", 0)
    for f in frames:
        sw.add_frame(f["im_id"], f, scene)
    targets = sw.finish()
    writer.write_targets(targets)
    reader = testbed.BopReader(tmp_path / "ds")
    assert reader.scenes("test") == [0]
    bop = reader.load_scene("test", 0)
    for gt, pose in zip(bop.images[0]["gts"], frames[0]["cam_from_obj"]):
        np.testing.assert_allclose(gt["cam_from_obj"], pose, atol=1e-6)
    # Scoring: the ground truth as results recalls everything; a shifted pose does not.
    rows = [{"scene_id": 0, "im_id": 0, "obj_id": int(o), "score": 1.0, "cam_from_obj": p}
            for o, p in zip(frames[0]["obj_ids"], frames[0]["cam_from_obj"])]
    scores = testbed.score(tmp_path / "ds", rows)
    assert scores["recall"] == pytest.approx(1.0)
    assert scores["bop19_average_recall"] > 0.9
    shifted = [dict(r, cam_from_obj=r["cam_from_obj"] + np.pad([[0, 0, 0, 0.2]], ((0, 3), (0, 0)))) for r in rows]
    assert testbed.score(tmp_path / "ds", shifted)["recall"] == 0.0


def test_errors_are_python_exceptions_with_the_cli_message(tmp_path):
    r = run_cli("generate", "--preset", "no_such_preset", "--out", str(tmp_path / "x"))
    cli_message = r.stderr.strip().split("error: ", 1)[1]
    with pytest.raises(RuntimeError) as e:
        testbed.load_preset("no_such_preset")
    assert str(e.value) == cli_message
    with pytest.raises(FileNotFoundError) as e:
        testbed.Scene.load(tmp_path / "missing.json")
    assert str(e.value) == f"{tmp_path / 'missing.json'}: cannot open file: no such file"
    r = run_cli("generate", "--preset", "tiny_test", "--sensor", "no_such_sensor", "--out", str(tmp_path / "y"))
    with pytest.raises(ValueError) as e:
        testbed.Generator("tiny_test", sensor="no_such_sensor")
    assert str(e.value) == r.stderr.strip().split("error: ", 1)[1]
    with pytest.raises(FileNotFoundError, match="no such directory"):
        testbed.BopReader(tmp_path / "no_dataset")
    with pytest.raises(FileNotFoundError, match="cannot open"):
        testbed.score(tmp_path, tmp_path / "missing.csv")
    with pytest.raises(ValueError, match="unknown model id 99999"):
        testbed.model_info(99999)
    with pytest.raises(RuntimeError, match="^mine.json: /instances: required key missing$"):
        testbed.Scene.from_json('{"cameras": 3}', "mine.json")


def test_two_threads_render_concurrently_with_the_gil_released():
    gen = testbed.Generator("tabletop_basic", seed=1)
    scene = gen.scene(0)
    renderers = [testbed.Renderer(), testbed.Renderer()]
    for r in renderers:
        r.set_scene(scene)
    results = [None, None]

    def work(k):
        results[k] = [renderers[k].render(scene.cameras[0], threads=1)["depth"].sum() for _ in range(3)]

    ticks = [0]
    stop = threading.Event()

    def count():  # pure Python: runs only while the renderers do not hold the GIL
        while not stop.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)] + [threading.Thread(target=count)]
    for t in threads:
        t.start()
    for t in threads[:2]:
        t.join(timeout=60)
    stop.set()
    threads[2].join()
    assert not any(t.is_alive() for t in threads), "deadlock"
    assert results[0] == results[1] and results[0][0] > 0
    assert ticks[0] > 10


def test_python_frame_costs_at_most_a_little_more_than_cpp():
    """Target 2 of the issue (python/README.md reports the figure): a 640 x 480 RGB-D frame with
    every ground-truth layer into numpy vs the same Capture timed in C++; median of 5 each.
    The bound here is looser than the 1.2x target: the CI machine is shared."""
    gen = testbed.Generator("tabletop_basic", seed=1001)
    scene = gen.scene(0)
    r = testbed.Renderer()
    r.set_scene(scene)
    cam = scene.cameras[0]
    assert (cam.width, cam.height) == (640, 480)
    r.capture(cam)  # warm up
    py_ms, cpp_ms = [], []
    for _ in range(5):  # interleaved: a change of the machine's load hits both
        t0 = time.perf_counter()
        f = r.capture(cam)
        py_ms.append((time.perf_counter() - t0) * 1000)
        assert f["rgb"].shape == (480, 640, 3)
        cpp_ms += r.time_capture_ms(cam, repeat=1)
    ratio = float(np.median(py_ms) / np.median(cpp_ms))
    print(f"python {np.median(py_ms):.1f} ms, C++ {np.median(cpp_ms):.1f} ms, ratio {ratio:.3f}")
    assert ratio < 1.5


def test_models_presets_and_seeds():
    models = testbed.models()
    assert len(models) > 10 and models[0]["id"] == 1
    info = testbed.model_info(models[0]["name"])
    assert info["diameter_m"] > 0 and info["triangles"] > 0
    assert "kinect_v1" in testbed.sensor_presets()
    p = testbed.load_preset("tiny_test")
    assert p.name == "tiny_test" and p.objects == [3, 5]
    assert testbed.scene_seed(5, 0) != testbed.scene_seed(5, 1)
    s = testbed.Generator("tiny_test", seed=2).scene(0)
    assert testbed.Scene.from_json(s.to_json()) == s
    cam = s.cameras[0]
    assert cam.K[0, 0] == 60 and cam.world_from_cam.shape == (4, 4)
    info_json = json.loads(s.to_json())
    assert len(info_json["instances"]) == 2
