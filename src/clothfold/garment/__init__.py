"""The T-shirt model: a two-panel sewn triangle mesh with an ArUco marker texture.

Bersch et al. (2011), Sec. IV-A and Fig. 2: a regular adult T-shirt printed with fiducial markers,
and "a triangle mesh representation" of it on which geodesic distances are computed (Sec. III-B
step 4, Sec. V). The paper builds that mesh from photographs of the flat shirt and annotates the
openings by hand; clothfold generates it procedurally (an extension).

Modules:

- :mod:`~clothfold.garment.shape`: the size chart, the outline dimensions and the flat outline;
- :mod:`~clothfold.garment.meshing`: panel triangulation and triangle quality;
- :mod:`~clothfold.garment.markers`: the marker layout and the texture atlas;
- :mod:`~clothfold.garment.mesh`: the :class:`TshirtMesh` type;
- :mod:`~clothfold.garment.build`: :func:`build_tshirt_mesh`, the sewn mesh;
- :mod:`~clothfold.garment.io`: OBJ / PNG / JSON reading and writing, the packaged default;
- :mod:`~clothfold.garment.subdivision`: the smooth render surface (Loop subdivision weights).

Frames, file formats and the properties of the packaged default are described in
``docs/garment.md`` and ``docs/conventions.md``. Regenerate the packaged default
(``data/tshirt_mesh/``) with ``clothfold build-mesh --out data/tshirt_mesh``.
"""

from __future__ import annotations

from .build import PANEL_GAP, build_tshirt_mesh
from .io import (
    FORMAT_VERSION,
    METADATA_FILENAME,
    OBJ_FILENAME,
    TEXTURE_FILENAME,
    build_mesh_files,
    export_obj,
    load_tshirt_mesh,
    parse_obj,
    read_tshirt_mesh,
    tshirt_mesh_path,
    write_tshirt_mesh,
)
from .markers import (
    BACK_MARKER_ID_OFFSET,
    CLOTH_COLOR,
    MARKER_DICTIONARY,
    MARKER_QUIET_ZONE,
    MARKER_SIZE,
    SHOULDER_MARKER_IDS,
    TEXTURE_RESOLUTION,
)
from .mesh import TshirtMesh
from .meshing import (
    DEFAULT_EDGE_LENGTH,
    MAX_EDGE_LENGTH,
    MIN_EDGE_LENGTH,
    MIN_TRIANGLE_QUALITY,
    check_triangle_quality,
    triangle_quality,
)
from .shape import (
    DEFAULT_SIZE,
    SHOULDER_GRASP_OFFSET,
    SIZE_CHART,
    TSHIRT_SIZES,
    TshirtDimensions,
    tshirt_dimensions,
)
from .subdivision import MAX_SUBDIVISION_LEVELS, SubdivisionSurface, loop_subdivision

__all__ = [
    "SIZE_CHART",
    "TshirtDimensions",
    "TSHIRT_SIZES",
    "DEFAULT_SIZE",
    "DEFAULT_EDGE_LENGTH",
    "MIN_EDGE_LENGTH",
    "MAX_EDGE_LENGTH",
    "PANEL_GAP",
    "MIN_TRIANGLE_QUALITY",
    "MARKER_DICTIONARY",
    "MARKER_SIZE",
    "MARKER_QUIET_ZONE",
    "BACK_MARKER_ID_OFFSET",
    "TEXTURE_RESOLUTION",
    "CLOTH_COLOR",
    "SHOULDER_GRASP_OFFSET",
    "SHOULDER_MARKER_IDS",
    "FORMAT_VERSION",
    "OBJ_FILENAME",
    "TEXTURE_FILENAME",
    "METADATA_FILENAME",
    "TshirtMesh",
    "tshirt_dimensions",
    "build_tshirt_mesh",
    "triangle_quality",
    "check_triangle_quality",
    "export_obj",
    "parse_obj",
    "write_tshirt_mesh",
    "read_tshirt_mesh",
    "tshirt_mesh_path",
    "load_tshirt_mesh",
    "build_mesh_files",
    "MAX_SUBDIVISION_LEVELS",
    "SubdivisionSurface",
    "loop_subdivision",
]
