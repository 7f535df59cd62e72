"""Saved views (clothfold.views_io): round trip, the 16-bit depth PNG, the cloud, bad inputs."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
import trimesh

import clothfold.views_io as views_io
from clothfold.errors import InvalidInputError
from clothfold.interface import View
from clothfold.perception import depth_to_points
from clothfold.procedure import StepRecord
from clothfold.transforms import make_pose
from clothfold.views_io import VIEW_FILES, ViewRecorder, load_view, load_views, save_view
from view_helpers import Camera, H, K, W, assert_views_equal, make_view


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_save_then_load_gives_the_same_view(tmp_path, dtype):
    view = make_view(dtype=dtype)
    out = save_view(view, tmp_path / "a" / "view_0000_scan", meta={"seed": 3, "step": 1})
    assert out == tmp_path / "a" / "view_0000_scan"
    assert sorted(p.name for p in out.iterdir()) == sorted(VIEW_FILES)
    loaded = load_view(out)
    assert_views_equal(view, loaded)
    assert np.isnan(loaded.depth[0, 0]) and np.isposinf(loaded.depth[0, 1])  # missing kept as is
    assert [p.name for p in (tmp_path / "a").iterdir()] == ["view_0000_scan"]  # no temporaries


def test_a_view_without_an_arm_or_grippers_round_trips(tmp_path):
    view = make_view()
    bare = View(view.rgb, view.depth, view.mask, view.intrinsics, view.camera_pose)
    loaded = load_view(save_view(bare, tmp_path / "v"))
    assert_views_equal(bare, loaded)
    assert loaded.arm is None and loaded.gripper_poses == {} and loaded.camera == "head"


def test_the_16_bit_depth_png_is_millimetres_within_1_mm_and_0_where_missing(tmp_path):
    view = make_view(dtype=np.float64)
    d = save_view(view, tmp_path / "v")
    png = cv2.imread(str(d / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert png.dtype == np.uint16 and png.shape == (H, W)
    assert list(png[0, :4]) == [0, 0, 0, 0] and png[1, 0] == 0  # NaN, inf, 0, < 0, > 65.535 m
    ok = png > 0
    assert ok.sum() == H * W - 5
    assert np.max(np.abs(png[ok] / 1000.0 - view.depth[ok])) <= 0.0005 + 1e-12
    # without the .npy the loader decodes the PNG: float32 metres, NaN where missing
    (d / "depth.npy").unlink()
    loaded = load_view(d)
    assert loaded.depth.dtype == np.float32
    assert np.all(np.isnan(loaded.depth[~ok]))
    assert np.max(np.abs(loaded.depth[ok] - view.depth[ok])) < 0.001


def test_uint16_millimetre_depth_is_saved_in_metres(tmp_path):
    view = make_view()
    mm = np.where(np.isfinite(view.depth) & (view.depth > 0) & (view.depth < 60), view.depth, 0)
    mm = np.rint(mm * 1000).astype(np.uint16)
    raw = View(view.rgb, mm, view.mask, view.intrinsics, view.camera_pose)
    d = save_view(raw, tmp_path / "v")
    loaded = load_view(d)
    assert loaded.depth.dtype == np.float32
    assert np.all(np.isnan(loaded.depth[mm == 0]))
    assert np.array_equal(np.rint(loaded.depth[mm > 0] * 1000).astype(np.uint16), mm[mm > 0])
    assert np.array_equal(cv2.imread(str(d / "depth.png"), cv2.IMREAD_UNCHANGED), mm)


def test_the_files_say_what_they_hold_and_nothing_else(tmp_path):
    view = make_view()
    d = save_view(view, tmp_path / "v", meta={"seed": 3, "kind": "scan", "step": 4})
    camera = json.loads((d / "camera.json").read_text())
    assert camera["camera"] == "side" and camera["convention"] == "opengl"
    assert camera["image_size"] == {"width": W, "height": H}
    assert camera["intrinsics"] == K.tolist() and camera["fx"] == 40.0 and camera["cy"] == 11.25
    assert np.array_equal(camera["camera_pose"], view.camera_pose)
    grippers = json.loads((d / "grippers.json").read_text())
    assert grippers["arm"] == "right" and grippers["shadows"] is True
    assert set(grippers["gripper_poses"]) == {"left", "right"}
    assert grippers["meta"] == {"seed": 3, "kind": "scan", "step": 4}
    mask = cv2.imread(str(d / "mask.png"), cv2.IMREAD_UNCHANGED)
    assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 255}
    assert np.array_equal(mask == 255, view.mask)
    rgb = cv2.cvtColor(cv2.imread(str(d / "rgb.png")), cv2.COLOR_BGR2RGB)  # RGB order on disk
    assert np.array_equal(rgb, view.rgb)
    text = " ".join(p.read_text() for p in d.glob("*.json")).lower()
    for word in ("truth", "vertices", "held_vertices"):  # a view carries no ground truth
        assert word not in text


def test_the_cloud_is_the_cloth_in_the_world_frame_with_its_colours(tmp_path):
    view = make_view()
    d = save_view(view, tmp_path / "v")
    cloud = trimesh.load(d / "cloud.ply")
    ok = view.mask & np.isfinite(view.depth) & (view.depth > 0)
    v, u = np.nonzero(ok)
    expected = depth_to_points(view.depth, K, mask=view.mask, camera_pose=view.camera_pose)
    assert len(cloud.vertices) == ok.sum() == len(expected)
    assert np.allclose(cloud.vertices, expected, atol=1e-5)  # float32 in the file
    assert np.array_equal(np.asarray(cloud.colors)[:, :3], view.rgb[v, u])


def test_a_camera_looking_down_puts_the_points_on_the_floor(tmp_path):
    # OpenGL camera 1 m above the origin looking down (its -z is world -z): depth 1 m -> z = 0
    view = View(
        rgb=np.full((H, W, 3), 7, np.uint8),
        depth=np.ones((H, W), np.float32),
        mask=np.ones((H, W), bool),
        intrinsics=K,
        camera_pose=make_pose(np.eye(3), [0.0, 0.0, 1.0]),
    )
    cloud = trimesh.load(save_view(view, tmp_path / "v") / "cloud.ply")
    assert len(cloud.vertices) == H * W and np.allclose(cloud.vertices[:, 2], 0.0, atol=1e-6)


def test_an_empty_mask_writes_an_empty_cloud(tmp_path):
    view = make_view()
    empty = View(view.rgb, view.depth, np.zeros((H, W), bool), view.intrinsics, view.camera_pose)
    d = save_view(empty, tmp_path / "v")
    assert (d / "cloud.ply").read_bytes().startswith(b"ply\n")
    assert b"element vertex 0\n" in (d / "cloud.ply").read_bytes()
    assert not load_view(d).mask.any()


def test_saving_again_replaces_a_saved_view_but_never_another_directory(tmp_path):
    first, second = make_view(0), make_view(1)
    d = save_view(first, tmp_path / "v")
    save_view(second, d)
    assert_views_equal(second, load_view(d))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v"]
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    with pytest.raises(InvalidInputError, match=r"^directory: .*is a directory that is not a"):
        save_view(first, other)
    (tmp_path / "file").write_text("x")
    with pytest.raises(InvalidInputError, match=r"^directory: .*is a file"):
        save_view(first, tmp_path / "file")
    assert (other / "notes.txt").read_text() == "keep me"


def test_an_interrupted_write_leaves_no_view_the_loader_accepts(tmp_path, monkeypatch):
    real = views_io._write_bytes
    written = []

    def failing(path, data):
        if len(written) == 3:
            raise KeyboardInterrupt  # killed half-way through the files
        written.append(path.name)
        real(path, data)

    monkeypatch.setattr(views_io, "_write_bytes", failing)
    with pytest.raises(KeyboardInterrupt):
        save_view(make_view(), tmp_path / "views" / "view_0000_scan")
    assert len(written) == 3
    assert list((tmp_path / "views").iterdir()) == []  # neither the view nor its temporary
    # a temporary left by a process killed outright (no clean-up) is not a view either
    monkeypatch.setattr(views_io, "_write_bytes", real)
    partial = tmp_path / "views" / ".view_0000_scan.123.tmp"
    save_view(make_view(), tmp_path / "done")
    partial.parent.mkdir(exist_ok=True)
    (tmp_path / "done").rename(partial)
    with pytest.raises(InvalidInputError, match="holds no saved views"):
        load_views(tmp_path / "views")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (dict(rgb=np.zeros((H, W), np.uint8)), r"^view\.rgb: expected shape \(H, W, 3\)"),
        (dict(rgb=np.zeros((H, W, 3), np.float32)), r"^view\.rgb: expected dtype uint8"),
        (dict(depth=np.zeros((H, W + 1))), r"^view\.depth: expected shape \(24, 32\)"),
        (dict(depth=np.zeros((H, W), bool)), r"^view\.depth: expected a real-valued"),
        (dict(mask=np.zeros((H, W), np.uint8)), r"^view\.mask: expected dtype bool"),
        (dict(mask=np.zeros((H + 1, W), bool)), r"^view\.mask: expected shape \(24, 32\)"),
        (dict(intrinsics=np.eye(4)), r"^view\.intrinsics: expected shape \(3, 3\)"),
        (dict(intrinsics=-K), r"^view\.intrinsics: expected fx"),
        (dict(camera_pose=np.eye(3)), r"^view\.camera_pose: expected shape \(4, 4\)"),
        (dict(camera_pose=2 * np.eye(4)), r"^view\.camera_pose"),
        (dict(gripper_poses={"left": np.eye(3)}), r"^view\.gripper_poses\['left'\]"),
    ],
)
def test_bad_views_are_refused_naming_the_array(tmp_path, change, message):
    v = make_view()
    fields = dict(
        rgb=v.rgb,
        depth=v.depth,
        mask=v.mask,
        intrinsics=v.intrinsics,
        camera_pose=v.camera_pose,
        gripper_poses=v.gripper_poses,
    )
    fields.update(change)
    with pytest.raises(InvalidInputError, match=message):
        save_view(View(**fields), tmp_path / "v")
    assert not (tmp_path / "v").exists()


def test_save_refuses_what_is_not_a_view_and_meta_that_is_not_json(tmp_path):
    with pytest.raises(InvalidInputError, match=r"^view: expected a clothfold\.View, got dict"):
        save_view({"rgb": 1}, tmp_path / "v")
    with pytest.raises(InvalidInputError, match=r"^meta: expected JSON-serialisable"):
        save_view(make_view(), tmp_path / "v", meta={"x": object()})
    with pytest.raises(InvalidInputError, match=r"^meta: expected a mapping or None, got list"):
        save_view(make_view(), tmp_path / "v", meta=[1])
    assert not (tmp_path / "v").exists()


def _saved(tmp_path):
    return save_view(make_view(), tmp_path / "v")


def test_load_refuses_a_directory_that_is_not_a_view(tmp_path):
    with pytest.raises(InvalidInputError, match=r"^directory: expected a saved view directory"):
        load_view(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InvalidInputError, match=r"^directory: .*empty is not a saved view"):
        load_view(tmp_path / "empty")
    with pytest.raises(InvalidInputError, match=r"^directory: .*holds no saved views"):
        load_views(tmp_path / "empty")
    with pytest.raises(InvalidInputError, match=r"^directory: expected a directory of saved"):
        load_views(tmp_path / "nowhere")


@pytest.mark.parametrize("name", ["rgb.png", "mask.png", "grippers.json"])
def test_load_names_a_missing_file(tmp_path, name):
    d = _saved(tmp_path)
    (d / name).unlink()
    with pytest.raises(InvalidInputError, match=rf"^directory: .*{name} is missing"):
        load_view(d)


def test_load_needs_one_of_the_two_depth_files(tmp_path):
    d = _saved(tmp_path)
    (d / "depth.npy").unlink()
    (d / "depth.png").unlink()
    with pytest.raises(InvalidInputError, match=r"depth\.png is missing"):
        load_view(d)


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("mask.png", np.zeros((H, W + 2), np.uint8), r"mask\.png: expected shape \(24, 32\)"),
        ("rgb.png", np.zeros((H - 1, W, 3), np.uint8), r"rgb\.png: expected shape \(24, 32, 3\)"),
        ("depth.npy", np.zeros((H, W - 1), np.float32), r"depth\.npy: expected shape \(24, 32\)"),
        ("depth.npy", np.zeros((H, W), np.int32), r"depth\.npy: expected float32 or float64"),
        ("depth.npy", b"not numpy", r"depth\.npy: expected a NumPy \.npy array"),
        ("rgb.png", b"not a png", r"rgb\.png: expected a PNG image"),
        ("camera.json", b"{", r"camera\.json: expected JSON"),
        ("camera.json", {"image_size": {"width": W}}, r"image_size: expected \{'width'"),
        (
            "camera.json",
            {"image_size": {"width": W, "height": H}, "intrinsics": [1, 2]},
            r"camera\.json: intrinsics: expected a 3x3 array",
        ),
        ("camera.json", {"convention": "opencv"}, r"convention: expected 'opengl'"),
        ("grippers.json", {"arm": "middle"}, r"grippers\.json: arm: expected one of"),
        ("grippers.json", {"gripper_poses": {"left": [[1]]}}, r"left: expected a 4x4 array"),
    ],
)
def test_load_refuses_malformed_files_naming_them(tmp_path, name, content, message):
    d = _saved(tmp_path)
    path = d / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, dict):
        data = {**json.loads(path.read_text()), **content}
        path.write_text(json.dumps(data))
    elif name.endswith(".npy"):
        np.save(path, content)
    else:
        cv2.imwrite(str(path), content)
    with pytest.raises(InvalidInputError, match=r"^directory: .*" + message):
        load_view(d)


def test_load_views_follows_the_index_or_sorts_the_directories(tmp_path):
    views = [make_view(k) for k in range(3)]
    for k, v in enumerate(views):
        save_view(v, tmp_path / "all" / f"view_{k:04d}_scan")
    for a, b in zip(load_views(tmp_path / "all"), views, strict=True):  # no index: by name
        assert_views_equal(a, b)
    (tmp_path / "all" / "index.json").write_text(
        json.dumps({"views": [{"directory": "view_0002_scan"}, {"directory": "view_0000_scan"}]})
    )
    loaded = load_views(tmp_path / "all")
    assert len(loaded) == 2
    assert_views_equal(loaded[0], views[2])
    assert_views_equal(loaded[1], views[0])
    assert len(load_views(tmp_path / "all" / "view_0001_scan")) == 1  # a view itself
    (tmp_path / "all" / "index.json").write_text(json.dumps({"views": [{"directory": "../x"}]}))
    with pytest.raises(InvalidInputError, match=r"index\.json: views: expected a list"):
        load_views(tmp_path / "all")


def test_the_recorder_saves_each_steps_views_in_order_with_an_index(tmp_path):
    robot = Camera()
    seen = []
    rec = ViewRecorder(robot, tmp_path / "seed_3", meta={"seed": 3}, then=seen.append)
    assert rec.robot.holding("left") and rec.robot.fault == "" and rec.robot.time == 0.0
    captured = []
    rec(StepRecord("pickup", 1.0, 1.0))  # a step without views
    captured += rec.robot.scan("left", 2)
    rec(StepRecord("scan", 1.0, 1.0))
    rec(StepRecord("estimate", 0.0, 1.0))
    captured += rec.robot.scan("left", 1)
    rec(StepRecord("look", 1.0, 1.0))
    captured += rec.robot.present_for_verification()
    rec(StepRecord("verify", 1.0, 1.0))
    assert [s.kind for s in seen] == ["pickup", "scan", "estimate", "look", "verify"]
    names = ["view_0000_scan", "view_0001_scan", "view_0002_look", "view_0003_verify"]
    names.append("view_0004_verify")
    assert rec.close() == [tmp_path / "seed_3" / n for n in names]
    index = json.loads((tmp_path / "seed_3" / "index.json").read_text())
    assert [e["directory"] for e in index["views"]] == names
    assert [e["step"] for e in index["views"]] == [1, 1, 3, 4, 4]
    assert [e["capture"] for e in index["views"]] == ["scan", "scan", "scan", "verify", "verify"]
    assert index["meta"] == {"seed": 3}
    loaded = load_views(tmp_path / "seed_3")
    for a, b in zip(loaded, captured, strict=True):
        assert_views_equal(a, b)
    meta = json.loads((tmp_path / "seed_3" / "view_0002_look" / "grippers.json").read_text())
    assert meta["meta"] == {
        "seed": 3,
        "view": 2,
        "step": 3,
        "kind": "look",
        "capture": "scan",
        "robot_time": 20.0,  # two captures of 10 s each
    }
    # a new recorder (an episode run again) clears the old views, and only those
    (tmp_path / "seed_3" / "notes.txt").write_text("mine")
    rec = ViewRecorder(Camera(), tmp_path / "seed_3")
    assert sorted(p.name for p in (tmp_path / "seed_3").iterdir()) == ["notes.txt"]
    rec.robot.scan("left", 1)
    assert rec.close() == [tmp_path / "seed_3" / "view_0000_scan"]  # a step that never ended


def test_the_recorder_refuses_bad_arguments(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InvalidInputError, match=r"^directory: expected a directory"):
        ViewRecorder(Camera(), tmp_path / "file")
    with pytest.raises(InvalidInputError, match=r"^then: expected a callable"):
        ViewRecorder(Camera(), tmp_path / "d", then=3)
    with pytest.raises(InvalidInputError, match=r"^meta: expected"):
        ViewRecorder(Camera(), tmp_path / "d", meta={"x": {1, 2}})


def test_views_io_does_not_import_mujoco():
    code = "import sys, clothfold.views_io; print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_recorder_saves_every_view_of_a_whole_procedure_run_and_changes_nothing(tmp_path):
    from dataclasses import dataclass, field

    from test_procedure import FakeRobot, kinds, make_procedure

    @dataclass
    class Viewing(FakeRobot):
        """The scripted fake robot, returning real views (and keeping them)."""

        captured: list = field(default_factory=list)

        def _take(self, n, arm):
            views = [make_view(len(self.captured) + i, arm=arm) for i in range(n)]
            self.captured += views
            return views

        def scan(self, arm, n_views):
            super().scan(arm, n_views)
            return self._take(n_views, arm)

        def present_for_verification(self):
            super().present_for_verification()
            return self._take(2, None)

    plain = make_procedure(FakeRobot(start=10, reach=3)).run(rng=0)
    robot = Viewing(start=10, reach=3)
    rec = ViewRecorder(robot, tmp_path / "views", meta={"seed": 0})
    record = make_procedure(rec.robot).run(rng=0, on_step=rec)
    assert rec.close() == rec.saved and len(rec.saved) == len(robot.captured) > 0
    assert kinds(record) == kinds(plain) and record.success  # recording changed nothing
    index = json.loads((tmp_path / "views" / "index.json").read_text())["views"]
    for e in index:
        assert record.steps[e["step"]].kind == e["kind"] in ("scan", "look", "verify")
    scans = [k for k, s in enumerate(record.steps) if s.kind in ("scan", "verify")]
    for k in scans:
        assert sum(e["step"] == k for e in index) == record.steps[k].info["n_views"]
    for a, b in zip(load_views(tmp_path / "views"), robot.captured, strict=True):
        assert_views_equal(a, b)
