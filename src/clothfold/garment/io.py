"""Reading and writing meshes: Wavefront OBJ, the texture PNG and the metadata JSON.

The one place where clothfold turns a mesh into files or bytes and back (trimesh's ``exchange``
package is the model): :func:`export_obj` / :func:`parse_obj` for OBJ text with per-corner texture
coordinates (``f v/vt``), used both for the packaged T-shirt (:func:`write_tshirt_mesh`,
:func:`read_tshirt_mesh`) and for the OBJ asset the simulator's scene hands to MuJoCo.

On disk a T-shirt is a directory of three files (format :data:`FORMAT_VERSION`):
:data:`OBJ_FILENAME`, :data:`TEXTURE_FILENAME` and :data:`METADATA_FILENAME`. The packaged default
lives in ``data/tshirt_mesh`` (inside the wheel: ``clothfold/data/tshirt_mesh``); regenerate it
with ``clothfold build-mesh --out data/tshirt_mesh`` (deterministic: a rebuild with the same
arguments is byte-identical).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._resources import data_dirs
from clothfold._validation import as_array
from clothfold.errors import ClothfoldError, InvalidInputError

from .build import build_tshirt_mesh
from .markers import TEXTURE_RESOLUTION
from .mesh import TshirtMesh, readonly
from .meshing import DEFAULT_EDGE_LENGTH, triangle_quality
from .shape import DEFAULT_SIZE

__all__ = [
    "FORMAT_VERSION",
    "OBJ_FILENAME",
    "TEXTURE_FILENAME",
    "METADATA_FILENAME",
    "export_obj",
    "parse_obj",
    "write_tshirt_mesh",
    "read_tshirt_mesh",
    "tshirt_mesh_path",
    "load_tshirt_mesh",
    "build_mesh_files",
]

FORMAT_VERSION = 1
"""Version of the on-disk format written by :func:`write_tshirt_mesh`."""

OBJ_FILENAME = "tshirt.obj"
"""Mesh file: ``v`` vertices, ``vt`` per-corner UVs, ``f v/vt`` faces (1-based, as OBJ)."""

TEXTURE_FILENAME = "tshirt_texture.png"
"""Texture atlas file (RGB PNG)."""

METADATA_FILENAME = "tshirt.json"
"""Metadata file: markers, landmarks, openings, size, edge length, format version."""

_GENERATOR = "clothfold build-mesh"
# The ``generator`` field of the metadata: the command that writes these files.


def export_obj(
    vertices: ArrayLike,
    faces: ArrayLike,
    uv: ArrayLike,
    face_uv: ArrayLike,
    *,
    digits: int | None = None,
    comments: Sequence[str] = (),
) -> str:
    """A triangle mesh with per-corner texture coordinates as Wavefront OBJ text.

    Lines: the ``comments`` (``# ...``), then ``v x y z`` per vertex, ``vt u v`` per texture
    coordinate and ``f a/ta b/tb c/tc`` per face (1-based indices, as OBJ), each line ending in a
    newline.
    Loaders that keep the vertex order (MuJoCo's ``flexcomp``, :func:`parse_obj`) give vertex i
    back as vertex i.

    Parameters
    ----------
    vertices : (V, 3) array_like of float
        Vertex positions [m].
    faces : (F, 3) array_like of int
        Triangles, indices into ``vertices``.
    uv : (T, 2) array_like of float
        Texture coordinates (``v`` up: image row 0 is ``v = 1``).
    face_uv : (F, 3) array_like of int
        Per-corner indices into ``uv``.
    digits : int or None, optional
        Fixed decimals of every coordinate (``"%.{digits}f"``); ``None`` (default) writes the
        shortest text that reads back bit-exactly (Python's ``repr``).
    comments : sequence of str, optional
        Comment lines written first, without the leading ``"# "``.

    Returns
    -------
    str
        The OBJ text (ASCII).

    Raises
    ------
    InvalidInputError
        On wrong shapes, NaN or infinite values, out-of-range indices, a negative ``digits`` or a
        comment that spans lines.
    """
    V = as_array(vertices, "vertices", (None, 3), min_len=3)
    F = as_array(faces, "faces", (None, 3), dtype=np.int64, min_len=1)
    T = as_array(uv, "uv", (None, 2), min_len=1)
    FT = as_array(face_uv, "face_uv", (len(F), 3), dtype=np.int64)
    if F.min() < 0 or F.max() >= len(V):
        raise InvalidInputError(f"faces: expected indices in [0, {len(V)}), got {F.max()}")
    if FT.min() < 0 or FT.max() >= len(T):
        raise InvalidInputError(f"face_uv: expected indices in [0, {len(T)}), got {FT.max()}")
    if digits is not None and (
        isinstance(digits, bool) or not isinstance(digits, int) or digits < 0
    ):
        raise InvalidInputError(f"digits: expected None or an integer >= 0, got {digits!r}")
    if isinstance(comments, str) or any(
        not isinstance(c, str) or "\n" in c or "\r" in c for c in comments
    ):
        raise InvalidInputError("comments: expected a sequence of single-line strings")

    def num(x: float) -> str:
        return repr(x) if digits is None else f"{x:.{digits}f}"

    lines = [f"# {c}" for c in comments]
    lines += [f"v {num(x)} {num(y)} {num(z)}" for x, y, z in V.tolist()]
    lines += [f"vt {num(u)} {num(v)}" for u, v in T.tolist()]
    f1, t1 = (F + 1).tolist(), (FT + 1).tolist()
    lines += [
        f"f {a}/{ta} {b}/{tb} {c}/{tc}" for (a, b, c), (ta, tb, tc) in zip(f1, t1, strict=True)
    ]
    return "\n".join(lines) + "\n"


def parse_obj(
    text: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
    """Vertices, texture coordinates and faces of OBJ text (the subset :func:`export_obj` writes).

    Parameters
    ----------
    text : str
        OBJ text: ``v``, ``vt`` and triangular ``f`` lines; other lines are skipped.

    Returns
    -------
    vertices : (V, 3) float64
    uv : (T, 2) float64
    faces : (F, 3) int64
        0-based vertex indices.
    face_uv : (F, 3) int64
        0-based texture-coordinate indices, -1 for a corner without one.

    Raises
    ------
    InvalidInputError
        If ``text`` is not a str or a face is not a triangle.
    """
    if not isinstance(text, str):
        raise InvalidInputError(f"text: expected a str, got {type(text).__name__}")
    v, vt, f, ft = [], [], [], []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            v.append([float(x) for x in parts[1:4]])
        elif parts[0] == "vt":
            vt.append([float(x) for x in parts[1:3]])
        elif parts[0] == "f":
            if len(parts) != 4:
                raise InvalidInputError(
                    f"OBJ: expected triangles, got a face with {len(parts) - 1} corners"
                )
            corner = [p.split("/") for p in parts[1:]]
            f.append([int(c[0]) - 1 for c in corner])
            ft.append([int(c[1]) - 1 if len(c) > 1 and c[1] else -1 for c in corner])
    return (
        np.array(v, dtype=np.float64).reshape(-1, 3),
        np.array(vt, dtype=np.float64).reshape(-1, 2),
        np.array(f, dtype=np.int64).reshape(-1, 3),
        np.array(ft, dtype=np.int64).reshape(-1, 3),
    )


def write_tshirt_mesh(mesh: TshirtMesh, directory: str | Path) -> Path:
    """Write the mesh as OBJ (with ``vt`` and ``f v/vt``), texture PNG and metadata JSON.

    Parameters
    ----------
    mesh : TshirtMesh
        The mesh to write.
    directory : str or Path
        Output directory (created if needed). Files: :data:`OBJ_FILENAME`,
        :data:`TEXTURE_FILENAME`, :data:`METADATA_FILENAME`.

    Returns
    -------
    Path
        The directory.

    Raises
    ------
    InvalidInputError
        If ``mesh`` is not a :class:`TshirtMesh` or ``directory`` is not a path to a directory.
    """
    if not isinstance(mesh, TshirtMesh):
        raise InvalidInputError(f"mesh: expected a TshirtMesh, got {type(mesh).__name__}")
    if not isinstance(directory, str | PathLike):
        raise InvalidInputError(
            f"directory: expected a str or path, got {type(directory).__name__}"
        )
    out = Path(directory)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"directory: expected a directory, got the file {str(out)!r}")
    out.mkdir(parents=True, exist_ok=True)
    comments = (
        f"clothfold T-shirt, size {mesh.size}, edge length {mesh.edge_length!r} m, "
        f"format {FORMAT_VERSION}",
        f"{mesh.n_vertices} vertices, {mesh.n_faces} faces; texture {TEXTURE_FILENAME}",
    )
    obj = export_obj(mesh.vertices, mesh.faces, mesh.uv, mesh.face_uv, comments=comments)
    (out / OBJ_FILENAME).write_text(obj, encoding="ascii")
    bgr = cv2.cvtColor(np.ascontiguousarray(mesh.texture), cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(out / TEXTURE_FILENAME), bgr, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise ClothfoldError(f"could not write {out / TEXTURE_FILENAME}")
    meta = {
        "format_version": FORMAT_VERSION,
        "generator": _GENERATOR,
        "size": mesh.size,
        "edge_length": mesh.edge_length,
        "panel_gap": mesh.panel_gap,
        "n_vertices": mesh.n_vertices,
        "n_faces": mesh.n_faces,
        "frame": "upright in x-z, z up, wearer's left at +x, front panel at y < 0",
        "texture": {
            "file": TEXTURE_FILENAME,
            "width": int(mesh.texture.shape[1]),
            "height": int(mesh.texture.shape[0]),
            "resolution_px_per_m": TEXTURE_RESOLUTION,
            "layout": "front u in [0, 0.5], back u in [0.5, 1] mirrored in x; pixel y = (1-v)*H",
        },
        "marker_dictionary": mesh.marker_dictionary,
        "marker_size": mesh.marker_size,
        "markers": [
            {
                "id": int(mid),
                "side": int(mesh.face_side[f]),
                "vertex": int(mesh.marker_vertices[int(mid)]),
                "face": int(f),
                "barycentric": b,
                "position": p,
                "corners": c,
            }
            for mid, f, b, p, c in zip(
                mesh.marker_ids.tolist(),
                mesh.marker_faces.tolist(),
                mesh.marker_barycentric.tolist(),
                mesh.marker_positions.tolist(),
                mesh.marker_corners.tolist(),
                strict=True,
            )
        ],
        "shoulder_vertices": list(mesh.shoulder_vertices),
        "openings": {k: v.tolist() for k, v in mesh.openings.items()},
        "face_side": mesh.face_side.tolist(),
    }
    (out / METADATA_FILENAME).write_text(json.dumps(meta, indent=1) + "\n", encoding="ascii")
    return out


def read_tshirt_mesh(directory: str | Path | Any) -> TshirtMesh:
    """Read a mesh written by :func:`write_tshirt_mesh`.

    Parameters
    ----------
    directory : str, Path or importlib Traversable
        Directory holding :data:`OBJ_FILENAME`, :data:`TEXTURE_FILENAME` and
        :data:`METADATA_FILENAME`.

    Returns
    -------
    TshirtMesh
        The mesh, vertex order as in the OBJ.

    Raises
    ------
    InvalidInputError
        If a file is missing, has another format version or is inconsistent.
    """
    if isinstance(directory, str | PathLike):
        d: Any = Path(directory)
    elif hasattr(directory, "joinpath") and hasattr(directory, "is_file"):
        d = directory
    else:
        raise InvalidInputError(
            f"directory: expected a str, path or Traversable, got {type(directory).__name__}"
        )
    files = {n: d.joinpath(n) for n in (OBJ_FILENAME, TEXTURE_FILENAME, METADATA_FILENAME)}
    missing = [n for n, p in files.items() if not p.is_file()]
    if missing:
        raise InvalidInputError(
            f"directory: expected the files {sorted(files)} in {str(d)!r}, missing {missing}"
        )
    meta = json.loads(files[METADATA_FILENAME].read_text(encoding="ascii"))
    if meta.get("format_version") != FORMAT_VERSION:
        raise InvalidInputError(
            f"directory: expected format_version {FORMAT_VERSION}, "
            f"got {meta.get('format_version')!r}"
        )
    v, vt, f, ft = parse_obj(files[OBJ_FILENAME].read_text(encoding="ascii"))
    if f.size == 0 or np.any(ft < 0) or f.min() < 0 or f.max() >= len(v) or ft.max() >= len(vt):
        raise InvalidInputError(
            f"directory: {OBJ_FILENAME} needs triangles with v/vt indices in range, got "
            f"{len(f)} faces over {len(v)} vertices and {len(vt)} texture coordinates"
        )
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(vt))):
        raise InvalidInputError(f"directory: {OBJ_FILENAME} contains NaN or infinite values")
    png = np.frombuffer(files[TEXTURE_FILENAME].read_bytes(), dtype=np.uint8)
    bgr = cv2.imdecode(png, cv2.IMREAD_COLOR)
    if bgr is None:
        raise InvalidInputError(f"directory: cannot decode {TEXTURE_FILENAME}")
    texture = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    markers = meta["markers"]
    face_side = np.array(meta["face_side"], dtype=np.int8)
    if face_side.shape != (len(f),):
        raise InvalidInputError(
            f"directory: face_side has {face_side.size} entries for {len(f)} faces"
        )
    ids = np.array([m["id"] for m in markers], dtype=np.int64)
    refs = {
        "marker vertex": ([m["vertex"] for m in markers], len(v)),
        "marker face": ([m["face"] for m in markers], len(f)),
        "shoulder vertex": (meta["shoulder_vertices"], len(v)),
        **{f"opening {k!r}": (val, len(v)) for k, val in meta["openings"].items()},
    }
    for what, (idx, upper) in refs.items():
        arr = np.asarray(idx, dtype=np.int64)
        if arr.size and (arr.min() < 0 or arr.max() >= upper):
            raise InvalidInputError(
                f"directory: {METADATA_FILENAME}: {what} index out of range [0, {upper}), "
                f"got [{int(arr.min())}, {int(arr.max())}]"
            )
    if np.any(np.diff(ids) <= 0):
        raise InvalidInputError(f"directory: {METADATA_FILENAME}: marker ids must be ascending")
    return TshirtMesh(
        vertices=readonly(v),
        faces=readonly(f),
        uv=readonly(vt),
        face_uv=readonly(ft),
        texture=readonly(texture),
        face_side=readonly(face_side),
        marker_ids=readonly(ids),
        marker_vertices={int(m["id"]): int(m["vertex"]) for m in markers},
        marker_faces=readonly(np.array([m["face"] for m in markers], dtype=np.int64)),
        marker_barycentric=readonly(
            np.array([m["barycentric"] for m in markers], dtype=np.float64).reshape(-1, 3)
        ),
        marker_positions=readonly(
            np.array([m["position"] for m in markers], dtype=np.float64).reshape(-1, 3)
        ),
        marker_corners=readonly(
            np.array([m["corners"] for m in markers], dtype=np.float64).reshape(-1, 4, 3)
        ),
        marker_size=float(meta["marker_size"]),
        marker_dictionary=str(meta["marker_dictionary"]),
        shoulder_vertices=(int(meta["shoulder_vertices"][0]), int(meta["shoulder_vertices"][1])),
        openings={
            k: readonly(np.array(val, dtype=np.int64)) for k, val in meta["openings"].items()
        },
        size=str(meta["size"]),
        edge_length=float(meta["edge_length"]),
        panel_gap=float(meta["panel_gap"]),
    )


def tshirt_mesh_path() -> Path:
    """Directory of the packaged default mesh (OBJ, PNG, JSON), for handing to MuJoCo.

    Looks for the wheel's package data ``clothfold/data/tshirt_mesh`` first, then for the
    repository's ``data/tshirt_mesh`` (editable install or source checkout).

    Raises
    ------
    ClothfoldError
        If neither exists.
    """
    candidates = [d / "tshirt_mesh" for d in data_dirs()]
    for c in candidates:
        if (c / OBJ_FILENAME).is_file() and (c / METADATA_FILENAME).is_file():
            return c
    raise ClothfoldError(
        "packaged T-shirt mesh not found (looked in "
        + ", ".join(str(c) for c in candidates)
        + "); regenerate it with `clothfold build-mesh --out data/tshirt_mesh`"
    )


@functools.lru_cache(maxsize=1)
def load_tshirt_mesh() -> TshirtMesh:
    """The packaged default T-shirt (size M, :data:`DEFAULT_EDGE_LENGTH`), cached.

    Returns
    -------
    TshirtMesh
        The same (immutable) object on every call.
    """
    return read_tshirt_mesh(tshirt_mesh_path())


def build_mesh_files(
    directory: str | Path, *, size: str = DEFAULT_SIZE, edge_length: float = DEFAULT_EDGE_LENGTH
) -> dict[str, Any]:
    """Build a T-shirt, write its three files and summarise it (``clothfold build-mesh``).

    Parameters
    ----------
    directory : str or Path
        Output directory (created if needed), as for :func:`write_tshirt_mesh`.
    size : {"S", "M", "L", "XL"}, optional
        T-shirt size; default :data:`~clothfold.garment.DEFAULT_SIZE`.
    edge_length : float, optional
        Target triangle edge length [m]; default :data:`~clothfold.garment.DEFAULT_EDGE_LENGTH`.

    Returns
    -------
    dict
        JSON-ready summary: ``out`` (the directory), ``size``, ``edge_length``, ``n_vertices``,
        ``n_faces``, ``markers_front``, ``markers_back``, ``marker_size`` [m], ``texture`` (the
        atlas shape ``[H, W, 3]``) and ``min_quality`` (the worst triangle's quality).

    Raises
    ------
    InvalidInputError
        On the input errors of :func:`~clothfold.garment.build_tshirt_mesh` and
        :func:`write_tshirt_mesh`.
    """
    mesh = build_tshirt_mesh(size, edge_length)
    out = write_tshirt_mesh(mesh, directory)
    sides = mesh.marker_sides
    return {
        "out": str(out),
        "size": mesh.size,
        "edge_length": mesh.edge_length,
        "n_vertices": mesh.n_vertices,
        "n_faces": mesh.n_faces,
        "markers_front": int(np.sum(sides == 0)),
        "markers_back": int(np.sum(sides == 1)),
        "marker_size": mesh.marker_size,
        "texture": list(mesh.texture.shape),
        "min_quality": float(triangle_quality(mesh.vertices, mesh.faces).min()),
    }
