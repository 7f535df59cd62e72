"""The OBJ / PNG / JSON files: the packaged default, round trips, the scene's OBJ bytes."""

import hashlib
import io
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from clothfold.errors import InvalidInputError
from clothfold.garment import (
    DEFAULT_EDGE_LENGTH,
    FORMAT_VERSION,
    METADATA_FILENAME,
    OBJ_FILENAME,
    PANEL_GAP,
    TEXTURE_FILENAME,
    build_tshirt_mesh,
    export_obj,
    load_tshirt_mesh,
    parse_obj,
    read_tshirt_mesh,
    tshirt_mesh_path,
    write_tshirt_mesh,
)


def test_fresh_build_equals_packaged_files(mesh):
    pkg = load_tshirt_mesh()
    assert pkg.vertices.shape == mesh.vertices.shape
    np.testing.assert_allclose(pkg.vertices, mesh.vertices, rtol=0, atol=1e-9)
    assert np.array_equal(pkg.faces, mesh.faces)
    np.testing.assert_allclose(pkg.uv, mesh.uv, rtol=0, atol=1e-12)
    assert np.array_equal(pkg.face_uv, mesh.face_uv)
    assert np.array_equal(pkg.texture, mesh.texture)
    assert np.array_equal(pkg.face_side, mesh.face_side)
    assert np.array_equal(pkg.marker_ids, mesh.marker_ids)
    assert pkg.marker_vertices == mesh.marker_vertices
    assert np.array_equal(pkg.marker_faces, mesh.marker_faces)
    np.testing.assert_allclose(pkg.marker_barycentric, mesh.marker_barycentric, atol=1e-12)
    np.testing.assert_allclose(pkg.marker_positions, mesh.marker_positions, atol=1e-9)
    np.testing.assert_allclose(pkg.marker_corners, mesh.marker_corners, atol=1e-9)
    assert pkg.shoulder_vertices == mesh.shoulder_vertices
    assert pkg.openings.keys() == mesh.openings.keys()
    for k in mesh.openings:
        assert np.array_equal(pkg.openings[k], mesh.openings[k])
    assert (pkg.size, pkg.edge_length, pkg.panel_gap) == ("M", DEFAULT_EDGE_LENGTH, PANEL_GAP)
    assert (pkg.marker_size, pkg.marker_dictionary) == (mesh.marker_size, mesh.marker_dictionary)
    meta = json.loads((tshirt_mesh_path() / METADATA_FILENAME).read_text())
    assert meta["format_version"] == FORMAT_VERSION
    assert meta["n_vertices"] == mesh.n_vertices and meta["n_faces"] == mesh.n_faces


def test_load_is_cached_and_immutable():
    a = load_tshirt_mesh()
    assert a is load_tshirt_mesh()
    with pytest.raises(ValueError, match="read-only"):
        a.vertices[0, 0] = 1.0
    with pytest.raises(AttributeError):
        a.size = "L"  # type: ignore[misc]


def test_packaged_directory_holds_the_three_files():
    d = tshirt_mesh_path()
    for name in (OBJ_FILENAME, TEXTURE_FILENAME, METADATA_FILENAME):
        assert (d / name).is_file()


def test_obj_round_trip_keeps_vertex_order(mesh):
    # A minimal OBJ parser, independent of the module's reader.
    text = (tshirt_mesh_path() / OBJ_FILENAME).read_text()
    v = [list(map(float, ln.split()[1:])) for ln in text.splitlines() if ln.startswith("v ")]
    vt = [list(map(float, ln.split()[1:])) for ln in text.splitlines() if ln.startswith("vt ")]
    f = [ln.split()[1:] for ln in text.splitlines() if ln.startswith("f ")]
    fv = np.array([[int(c.split("/")[0]) - 1 for c in row] for row in f])
    ft = np.array([[int(c.split("/")[1]) - 1 for c in row] for row in f])
    assert np.array_equal(np.array(v), mesh.vertices)  # bit-exact, same order
    assert np.array_equal(np.array(vt), mesh.uv)
    assert np.array_equal(fv, mesh.faces) and np.array_equal(ft, mesh.face_uv)


def test_write_read_round_trip(tmp_path):
    m = build_tshirt_mesh("S", 0.07)
    write_tshirt_mesh(m, tmp_path / "s")
    r = read_tshirt_mesh(tmp_path / "s")
    assert np.array_equal(r.vertices, m.vertices) and np.array_equal(r.faces, m.faces)
    assert np.array_equal(r.uv, m.uv) and np.array_equal(r.face_uv, m.face_uv)
    assert np.array_equal(r.texture, m.texture)
    assert np.array_equal(r.marker_corners, m.marker_corners)
    assert r.marker_vertices == m.marker_vertices and r.shoulder_vertices == m.shoulder_vertices
    assert (r.size, r.edge_length) == ("S", 0.07)


def test_read_rejects_missing_files_and_other_versions(tmp_path):
    with pytest.raises(InvalidInputError, match=r"directory: expected the files .* missing"):
        read_tshirt_mesh(tmp_path)
    write_tshirt_mesh(build_tshirt_mesh("M", 0.08), tmp_path)
    meta = json.loads((tmp_path / METADATA_FILENAME).read_text())
    meta["format_version"] = 999
    (tmp_path / METADATA_FILENAME).write_text(json.dumps(meta))
    with pytest.raises(InvalidInputError, match="format_version 1, got 999"):
        read_tshirt_mesh(tmp_path)
    with pytest.raises(InvalidInputError, match="mesh: expected a TshirtMesh"):
        write_tshirt_mesh("not a mesh", tmp_path)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="directory: expected a str or path, got int"):
        write_tshirt_mesh(load_tshirt_mesh(), 3)  # type: ignore[arg-type]
    (tmp_path / "file").write_text("x")
    with pytest.raises(InvalidInputError, match="directory: expected a directory"):
        write_tshirt_mesh(load_tshirt_mesh(), tmp_path / "file")


def test_read_rejects_bad_arguments_and_corrupt_metadata(tmp_path):
    with pytest.raises(InvalidInputError, match="directory: expected a str, path or Traversable"):
        read_tshirt_mesh(5)
    write_tshirt_mesh(build_tshirt_mesh("M", 0.08), tmp_path)
    meta = json.loads((tmp_path / METADATA_FILENAME).read_text())
    meta["markers"][3]["vertex"] = 10_000
    (tmp_path / METADATA_FILENAME).write_text(json.dumps(meta))
    with pytest.raises(InvalidInputError, match=r"marker vertex index out of range \[0, \d+\)"):
        read_tshirt_mesh(tmp_path)


def test_packaged_data_found_in_a_wheel_layout(tmp_path):
    # A non-editable install puts the data at clothfold/data/tshirt_mesh inside the package
    # (pyproject force-include); importlib.resources must find it there, not in the repository.
    import shutil
    import subprocess
    import sys

    import clothfold

    pkg = tmp_path / "site" / "clothfold"
    shutil.copytree(
        Path(clothfold.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__", "data")
    )
    shutil.copytree(tshirt_mesh_path(), pkg / "data" / "tshirt_mesh")
    code = (
        "import clothfold.garment as g; p = g.tshirt_mesh_path(); m = g.load_tshirt_mesh(); "
        "print(p); print(m.n_vertices)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(tmp_path / "site"), "PATH": "/usr/bin:/bin"},
    )
    path, n = out.stdout.split()
    assert Path(path) == pkg / "data" / "tshirt_mesh"
    assert int(n) == load_tshirt_mesh().n_vertices


@pytest.mark.sim
def test_mujoco_flexcomp_loads_the_packaged_files_and_markers_are_detectable():
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    mujoco = pytest.importorskip("mujoco")
    mesh, d = load_tshirt_mesh(), tshirt_mesh_path()
    xml = f"""<mujoco><compiler angle="radian"/>
      <option timestep="0.002" integrator="discrete" solver="CG"/>
      <visual><global offwidth="640" offheight="480"/></visual>
      <asset><texture name="t" type="2d" file="{d / TEXTURE_FILENAME}"/>
        <material name="m" texture="t" specular="0.1"/></asset>
      <worldbody><light pos="0 0 3" dir="0 0 -1" directional="true"/>
        <camera name="front" pos="0 -1 0.97" xyaxes="1 0 0 0 0 1" fovy="50"/>
        <camera name="back" pos="0 1 0.97" xyaxes="-1 0 0 0 0 1" fovy="50"/>
        <flexcomp name="shirt" type="mesh" file="{d / OBJ_FILENAME}" pos="0 0 0.6" dim="2"
                  radius="0.004" mass="0.2" material="m">
          <contact selfcollide="auto" condim="1"/>
          <elasticity young="5e5" poisson="0.3" thickness="1e-3" elastic2d="both"/>
        </flexcomp></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    offset = np.array([0.0, 0.0, 0.6])
    np.testing.assert_allclose(data.flexvert_xpos, mesh.vertices + offset, atol=1e-6)
    assert data.ncon == 0  # the panel gap keeps the flat shirt free of self-contacts
    dic = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, mesh.marker_dictionary))
    detector = cv2.aruco.ArucoDetector(dic, cv2.aruco.DetectorParameters())
    with mujoco.Renderer(model, 480, 640) as renderer:
        for side, cam in enumerate(("front", "back")):
            renderer.update_scene(data, camera=cam)
            gray = cv2.cvtColor(renderer.render(), cv2.COLOR_RGB2GRAY)
            corners, ids, _ = detector.detectMarkers(gray)
            expected = mesh.marker_ids[mesh.marker_sides == side]
            assert ids is not None and sorted(ids.ravel().tolist()) == expected.tolist()
            # marker centres projected through the pinhole land on the detections
            cid = model.camera(cam).id
            f = 240 / np.tan(model.cam_fovy[cid] * np.pi / 360)
            R, p = data.cam_xmat[cid].reshape(3, 3), data.cam_xpos[cid]
            for c, mid in zip(corners, ids.ravel(), strict=True):
                k = int(np.searchsorted(mesh.marker_ids, mid))
                q = (mesh.marker_positions[k] + offset - p) @ R
                uv = [319.5 + f * q[0] / -q[2], 239.5 - f * q[1] / -q[2]]
                assert np.linalg.norm(c.reshape(4, 2).mean(axis=0) - uv) < 1.5


def test_rebuild_writes_the_packaged_files_byte_for_byte(mesh, tmp_path):
    write_tshirt_mesh(mesh, tmp_path)
    for name in (OBJ_FILENAME, TEXTURE_FILENAME, METADATA_FILENAME):
        assert (tmp_path / name).read_bytes() == (tshirt_mesh_path() / name).read_bytes(), name


def _savetxt_obj(m) -> bytes:
    """The simulator's OBJ asset as it has always been written (numpy.savetxt, 9 decimals)."""
    buf = io.StringIO()
    np.savetxt(buf, m.vertices, fmt="v %.9f %.9f %.9f")
    np.savetxt(buf, m.uv, fmt="vt %.9f %.9f")
    corners = np.stack([m.faces + 1, m.face_uv + 1], axis=-1).reshape(len(m.faces), 6)
    np.savetxt(buf, corners, fmt="f %d/%d %d/%d %d/%d")
    return buf.getvalue().encode()


def test_scene_obj_bytes_are_unchanged():
    # The bytes the simulator's scene compiles (digits=9): any change moves the rest shape and so
    # every trajectory. Reference: the writer the scene used before it shared export_obj.
    pkg = load_tshirt_mesh()
    data = export_obj(pkg.vertices, pkg.faces, pkg.uv, pkg.face_uv, digits=9).encode()
    assert data == _savetxt_obj(pkg)
    assert hashlib.sha256(data).hexdigest() == (
        "32d004bae20fca3d960648cd18f82a55d2a7473b6fdcef733fe22e49297e8f4a"
    )
    m = build_tshirt_mesh("S", 0.07)
    assert export_obj(m.vertices, m.faces, m.uv, m.face_uv, digits=9).encode() == _savetxt_obj(m)


def test_export_parse_round_trip(mesh):
    text = export_obj(mesh.vertices, mesh.faces, mesh.uv, mesh.face_uv, comments=["a", "b c"])
    assert text.startswith("# a\n# b c\nv ") and text.endswith("\n")
    v, vt, f, ft = parse_obj(text)
    assert np.array_equal(v, mesh.vertices) and np.array_equal(vt, mesh.uv)  # bit-exact
    assert np.array_equal(f, mesh.faces) and np.array_equal(ft, mesh.face_uv)
    # fixed decimals: within half a unit of the last digit
    v9, vt9, f9, ft9 = parse_obj(
        export_obj(mesh.vertices, mesh.faces, mesh.uv, mesh.face_uv, digits=9)
    )
    assert np.max(np.abs(v9 - mesh.vertices)) <= 5e-10 and np.max(np.abs(vt9 - mesh.uv)) <= 5e-10
    assert np.array_equal(f9, mesh.faces) and np.array_equal(ft9, mesh.face_uv)


def test_export_obj_known_text():
    V, F = [[0, 0, 0], [1, 0, 0], [0, 0.1, 1]], [[0, 1, 2]]
    text = export_obj(V, F, [[0, 0], [1, 0.5]], [[0, 1, 1]], digits=2)
    assert text.splitlines() == [
        "v 0.00 0.00 0.00",
        "v 1.00 0.00 0.00",
        "v 0.00 0.10 1.00",
        "vt 0.00 0.00",
        "vt 1.00 0.50",
        "f 1/1 2/2 3/2",
    ]
    assert text.endswith("\n")
    assert export_obj(V, F, [[0, 0]], [[0, 0, 0]]).splitlines()[2] == "v 0.0 0.1 1.0"


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"faces": [[0, 1, 3]]}, r"faces: expected indices in \[0, 3\), got 3"),
        ({"face_uv": [[0, 0, 1]]}, r"face_uv: expected indices in \[0, 1\), got 1"),
        ({"face_uv": [[0, 0, 0], [0, 0, 0]]}, r"face_uv: expected shape \(1, 3\)"),
        ({"vertices": [[0, 0, 0], [1, 0, 0], [np.nan, 0, 1]]}, "vertices: contains 1 NaN"),
        ({"uv": np.zeros((0, 2))}, "uv: expected at least 1"),
        ({"digits": -1}, "digits: expected None or an integer >= 0, got -1"),
        ({"digits": 2.0}, "digits: expected None or an integer"),
        ({"comments": "one"}, "comments: expected a sequence of single-line strings"),
        ({"comments": ["a\nb"]}, "comments: expected a sequence of single-line strings"),
    ],
)
def test_export_obj_rejects_bad_input(kwargs, pattern):
    args = {
        "vertices": [[0, 0, 0], [1, 0, 0], [0, 0, 1]],
        "faces": [[0, 1, 2]],
        "uv": [[0, 0]],
        "face_uv": [[0, 0, 0]],
    }
    args.update(kwargs)
    with pytest.raises(InvalidInputError, match=pattern):
        export_obj(**args)


def test_parse_obj_rejects_quads_and_non_text():
    with pytest.raises(InvalidInputError, match="OBJ: expected triangles, got a face with 4"):
        parse_obj("v 0 0 0\nf 1 1 1 1\n")
    with pytest.raises(InvalidInputError, match="text: expected a str, got bytes"):
        parse_obj(b"v 0 0 0")  # type: ignore[arg-type]
    v, vt, f, ft = parse_obj("# c\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert v.shape == (3, 3) and vt.shape == (0, 2) and f.tolist() == [[0, 1, 2]]
    assert ft.tolist() == [[-1, -1, -1]]
