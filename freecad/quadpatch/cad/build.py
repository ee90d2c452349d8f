"""build_shape(): a Decomposition -> one FreeCAD shape with shared edges, plus its report.

The geometry and topology are decided in numpy (:mod:`topology`); FreeCAD is
only asked to read the result and to measure it, so the measurements in the
report are OpenCASCADE's, not our own opinion of what we built.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional

import numpy as np

from ..core import pipeline
from ..core.model import Decomposition, MeshError, plain_number
from ..core.parameters import DEGREES
from ..fcenv import load_part
from .topology import Assembly, assemble

#: Closed solids keep their volume within this fraction of the mesh's (see fit_volume): loose enough
#: for the true bulge of a smooth surface over a coarse mesh, tight enough to catch an overshoot.
VOLUME_TOLERANCE = 0.01

#: At most this many vertices / shared edges are measured with OpenCASCADE for the report
#: (spread evenly; the report says how many).  Every one of them is exact by construction,
#: so the samples check the reader and the file format, not the arithmetic.
MAX_VERTEX_CHECKS = 20_000
MAX_EDGE_CHECKS = 5_000

#: Peak memory per input triangle of a whole conversion (decompose + build_shape
#: + STEP), with a margin over what million-triangle meshes need (small meshes
#: are dominated by FreeCAD's own fixed cost).  A mesh that would need more than the
#: available memory (this budget, margin included, against
#: core.pipeline.available_memory) is refused up front instead of swapping the
#: machine to a halt or being killed by the kernel hours later.
CAD_BYTES_PER_TRIANGLE = 4000


def check_cad_memory(ntri: int, counted: str = "the mesh has") -> None:
    """Refuse up front (MeshError) a mesh whose conversion would exhaust the machine.

    Callers that decompose first check here before decomposing and pass
    ``memory_guard=False`` to build_shape: checked after it, the
    decomposition's own memory would count against the mesh.  ``ntri`` may
    be a file's announced count, before the file is read (``counted`` then
    says so).
    """
    pipeline.check_memory(ntri, bytes_per_triangle=CAD_BYTES_PER_TRIANGLE, what="converting it to CAD surfaces",
                          counted=counted)


@dataclass
class BuildResult:
    """shape: Part.Solid, Part.Shell or Part.Compound; face_patch: patch index per shape face (-1: triangle).

    face_triangle: leftover triangle index per shape face (-1: patch).
    report keys: faces, patches, triangle_faces, skipped_triangles (degenerate
    leftovers, which leave a slit), segments (BRep edges), free_edges /
    free_mesh_edges (BRep edges / mesh edges used by one face only),
    nonmanifold_edges / nonmanifold_mesh_edges (segments / mesh edges of three
    or more faces: the shells are split along them, so that every shell is
    manifold and a STEP reader takes the file as written; see
    topology._split_nonmanifold), warnings (one sentence when the mesh was
    split so), inconsistent_edges (orientation conflicts: a
    non-orientable input), reoriented_faces, shells, solids, closed, valid,
    max_vertex_distance and vertex_samples, max_gap and gap_samples (both
    measured by OpenCASCADE on the built shape), volume (exact quadrature of
    the closed components' faces), occ_volume (OpenCASCADE's estimate, rough
    on many-span faces), mesh_volume, volume_error, bbox_diagonal,
    pole_quantum (the 3D poles were rounded to multiples of it to shorten
    the STEP file; see breptext.pole_quantum), coarse_pole_quantum (the
    interior patch poles that no vertex rests on alone were rounded to this;
    see netround), degree, handle_scale, seconds per stage.
    """

    shape: object
    face_patch: List[int]
    report: Dict
    face_triangle: List[int] = field(default_factory=list)
    assembly: Optional[Assembly] = None   # the records the shape was read from (STEP is written from them)


def _typed(Part, shape):
    kind = shape.ShapeType
    if kind == "Solid":
        return shape.Solids[0]
    if kind == "Shell":
        return shape.Shells[0]
    if kind == "Compound":
        return Part.Compound(shape.childShapes())
    return shape


def shape_from_brep_text(text: str):
    """OpenCASCADE's reader applied to BRep text (what build_shape uses)."""
    Part = load_part()
    shape = Part.Shape()
    shape.importBrepFromString(text, False)  # no progress indicator: may run off the GUI thread
    if shape.isNull():
        raise RuntimeError("OpenCASCADE could not read the generated BRep text")
    return _typed(Part, shape)


def _vertex_distance(faces, face_patch, dec, asm: Assembly, limit):
    """Largest distance of a patch's grid vertex from its face's surface, by OCC evaluation."""
    worst = 0.0
    count = 0
    jobs = []
    for fi, p in enumerate(face_patch):
        if p >= 0:
            jobs.append((fi, p))
    total = sum(dec.patches[p].grid.size for _, p in jobs)
    step = max(1, math.ceil(total / max(1, limit)))
    k = 0
    for fi, p in jobs:
        g = np.asarray(dec.patches[p].grid)
        surf = faces[fi].Surface
        m, n = g.shape[0] - 1, g.shape[1] - 1
        u0, u1, v0, v1 = faces[fi].ParameterRange
        exchanged = m != n and (u1 - u0, v1 - v0) == (n, m)     # breptext wrote u and v the other way
        for i in range(m + 1):
            for j in range(n + 1):
                if k % step == 0:
                    q = surf.value(float(j), float(i)) if exchanged else surf.value(float(i), float(j))
                    x = dec.vertices[g[i, j]]
                    d = math.sqrt((q.x - x[0]) ** 2 + (q.y - x[1]) ** 2 + (q.z - x[2]) ** 2)
                    worst = max(worst, d)
                    count += 1
                k += 1
    return worst, count


def _edge_gap(shape, faces, limit):
    """Largest distance between neighbouring faces along their shared edges, by OCC evaluation.

    For every shared edge (sampled down to ``limit`` edges) both faces'
    surfaces are evaluated at the edge's pcurve points at the middle of each
    span and compared with each other and with the edge's 3D curve.
    """
    worst = 0.0
    count = 0
    edges = shape.Edges
    step = max(1, math.ceil(len(edges) / max(1, limit)))
    for ei in range(0, len(edges), step):
        e = edges[ei]
        pts = []
        k = e.LastParameter - e.FirstParameter
        t = e.FirstParameter + 0.5 * min(1.0, k)
        for idx in range(1, 3):
            try:
                c2, surf, _pl, _a, _b = e.curveOnSurface(idx - 1)
            except Exception:
                break
            uv = c2.value(t)
            pts.append(surf.value(uv.x, uv.y))
        if len(pts) < 2:
            continue
        p3 = e.valueAt(t)
        d = max((pts[0] - pts[1]).Length, (pts[0] - p3).Length, (pts[1] - p3).Length)
        worst = max(worst, d)
        count += 1
    return worst, count


def _volume_error(asm: Assembly):
    if asm.mesh_volume <= 0 or not any(c["closed"] for c in asm.components):
        return None
    return abs(asm.volume - asm.mesh_volume) / asm.mesh_volume


def _nonmanifold_warning(asm: Assembly, shells: int) -> List[str]:
    """The report's sentence for a mesh with edges of three or more faces (else nothing).

    Such a mesh is not one manifold surface, so it is written as manifold
    pieces split along those edges (topology._split_nonmanifold); the user
    should know that the file holds several shells and why.
    """
    if not asm.nonmanifold_segments:
        return []
    n = asm.nonmanifold_mesh_edges
    return [f"the mesh has {n} edge{'s' if n != 1 else ''} shared by more than two faces (non-manifold); written as "
            f"{shells} separate shell{'s' if shells != 1 else ''}, split along {'them' if n != 1 else 'it'}"]




def _checked_degree(degree):
    """``degree`` as a plain int if it is 1 or 3 (numpy integers too), else MeshError naming it."""
    value = plain_number(degree, whole=True)
    if value not in DEGREES:
        raise MeshError(f"degree must be 1 or 3, got {degree!r}")
    return value


def _fitted_assembly(decomposition, degree, keep_triangles, fit_volume, tangent_seams=True):
    """(Assembly, handle_scale): the assembly, its handles shortened if a closed solid's volume needs it.

    A smooth fit through a coarse mesh's vertices bulges past its flat
    triangles by about the mesh's own sampling error.  Where that exceeds
    the volume tolerance, the tangent handles are shortened (volume is close
    to linear in their length) until the solid holds the mesh's volume.
    """
    asm = assemble(decomposition, degree=degree, keep_triangles=keep_triangles, tangent_seams=tangent_seams)
    scale = 1.0
    if fit_volume and degree == 3:
        for _ in range(3):
            err = _volume_error(asm)
            if err is None or err <= VOLUME_TOLERANCE:
                break
            scale = max(0.0, scale * (1.0 - (err - 0.8 * VOLUME_TOLERANCE) / err))
            asm = assemble(decomposition, degree=degree, keep_triangles=keep_triangles, handle_scale=scale,
                           tangent_seams=tangent_seams)
    return asm, scale


def _assembly_report(decomposition, asm: Assembly, degree, scale) -> Dict:
    """The report's entries that the assembly decided (before OpenCASCADE reads it)."""
    return {
        "degree": degree,
        "handle_scale": scale,
        "patches": len(decomposition.patches),
        "triangle_faces": sum(1 for p in asm.face_patch if p < 0),
        "skipped_triangles": len(asm.skipped_triangles),
        "segments": asm.segments,
        "free_edges": asm.free_segments,
        "free_mesh_edges": asm.free_mesh_edges,
        "nonmanifold_edges": asm.nonmanifold_segments,
        "nonmanifold_mesh_edges": asm.nonmanifold_mesh_edges,
        "inconsistent_edges": asm.inconsistent_segments,
        "reoriented_faces": asm.reoriented_faces,
        "mesh_volume": asm.mesh_volume,
        "bbox_diagonal": asm.bbox_diagonal,
        "pole_quantum": asm.pole_quantum,
        "coarse_pole_quantum": asm.coarse_quantum,
        "max_gap": 0.0,
    }


def _measure(report: Dict, shape, asm: Assembly, decomposition, check: bool) -> None:
    """The report's entries measured on the shape OpenCASCADE read (validity and distances only with check).

    OpenCASCADE's Volume integrates each face with a fixed number of Gauss
    points, not per span, and is off by percents on many-span faces; the
    report's volume is the exact per-cell quadrature of the same faces.
    """
    faces = shape.Faces
    report["faces"] = len(faces)
    shells = shape.Shells
    report["shells"] = len(shells)
    report["solids"] = len(shape.Solids)
    report["warnings"] = _nonmanifold_warning(asm, len(shells))
    report["closed"] = bool(shells) and all(s.isClosed() for s in shells) and all(c["closed"] for c in asm.components)
    volume = asm.volume
    report["volume"] = volume
    report["occ_volume"] = float(sum(s.Volume for s in shape.Solids)) if (check and shape.Solids) else None
    mv = asm.mesh_volume
    report["volume_error"] = abs(volume - mv) / mv if (shape.Solids and mv > 0) else None
    if check:
        report["valid"] = bool(shape.isValid())
        report["max_vertex_distance"], report["vertex_samples"] = _vertex_distance(
            faces, asm.face_patch, decomposition, asm, MAX_VERTEX_CHECKS)
        report["max_gap"], report["gap_samples"] = _edge_gap(shape, faces, MAX_EDGE_CHECKS)
    else:
        report["valid"] = None
        report["max_vertex_distance"] = None


def _measure_records(report: Dict, asm: Assembly, decomposition) -> None:
    """The report's entries measured without OpenCASCADE reading the shape, in numpy from the records.

    ``valid`` here is the structure's: every edge joins at most two faces
    with opposite senses (no orientation conflict); ``valid_check`` says which
    check gave it.  Vertex distances, gaps, the normal breaks across shared
    edges (``continuity``) and FreeCAD's default against the true volume and
    area (``mass_error``) come from cad/measure.py.
    """
    report["faces"] = len(asm.face_patch)
    report["shells"] = len(asm.components)
    report["solids"] = sum(1 for c in asm.components if c["closed"])
    report["warnings"] = _nonmanifold_warning(asm, len(asm.components))
    report["closed"] = bool(asm.components) and all(c["closed"] for c in asm.components)
    report["volume"] = asm.volume
    mv = asm.mesh_volume
    report["volume_error"] = abs(asm.volume - mv) / mv if (report["solids"] and mv > 0) else None
    report["valid"] = asm.inconsistent_segments == 0
    report["valid_check"] = "structure"
    from .measure import measure as measure_records     # numpy, from the records (cad/measure.py)
    m = measure_records(asm, decomposition)
    report["max_vertex_distance"] = m["max_vertex_distance"]
    report["max_gap"] = m["max_gap"]
    report["continuity"] = m["continuity"]
    report["mass_error"] = m["mass_error"]
    report["occ_volume"] = m["mass_error"]["volume_default"] if report["solids"] else None


def analytic_result(decomposition: Decomposition) -> Optional[BuildResult]:
    """The all-analytic solid of the decomposition's mesh (cad/analyticshell.py), or None when some
    triangle is in no analytic region, a face has a layout it does not build, or OpenCASCADE does not
    read the result as one valid closed solid (the caller then builds patches)."""
    from ..core.primitives import segment
    from .analyticshell import AnalyticShellError, build_analytic_solid
    V, T = decomposition.vertices, decomposition.triangles
    seg = segment(V, T)
    if len(T) == 0 or not (seg.region >= 0).all():
        return None
    try:
        shape, rep = build_analytic_solid(V, T, seg)
    except AnalyticShellError:
        return None
    faces = shape.Faces
    closed = bool(shape.Shells) and all(s.isClosed() for s in shape.Shells)
    if not (shape.isValid() and shape.Solids and closed):
        return None           # not what the mesh promised: build it from patches instead
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    report = {"degree": 3, "handle_scale": 1.0, "patches": 0, "triangle_faces": 0, "skipped_triangles": 0,
              "faces": len(faces), "face_kinds": dict(rep.get("face_kinds", {})), "shells": len(shape.Shells),
              "solids": len(shape.Solids), "closed": closed, "valid": True,
              "valid_check": "opencascade", "free_edges": 0 if closed else None, "warnings": [],
              "volume": float(shape.Volume) if shape.Solids else None, "occ_volume": None,
              "max_gap": rep.get("largest_gap"), "max_vertex_distance": None, "bbox_diagonal": diag}
    return BuildResult(shape=shape, face_patch=[-1] * len(faces), report=report, face_triangle=[-1] * len(faces))


def build_shape(decomposition: Decomposition, degree: int = 3, keep_triangles: bool = True,
                progress: Optional[Callable[[str, float], None]] = None,
                check: bool = True, fit_volume: bool = True, memory_guard: bool = True,
                opencascade: bool = True, tangent_seams: bool = True, analytic: bool = False) -> BuildResult:
    """One face per patch (and per leftover triangle), joined on shared edges.

    Closed components become ``Part.Solid``s, open ones ``Part.Shell``s; more
    than one component gives a ``Part.Compound``.  Raises MeshError for bad
    input (degree other than 1 or 3, malformed patches, nothing to build)
    and for a mesh too big for the available memory (check_cad_memory;
    ``memory_guard=False`` for a caller that checked before decomposing, as
    run_convert and the document feature do).
    ``fit_volume`` (default) shortens the tangent handles of a coarse closed
    mesh until the solid's volume is within VOLUME_TOLERANCE of the mesh's (a
    smooth surface through a coarse mesh's vertices rightly bulges past its
    flat triangles: a tessellated sphere's true volume is ~0.7 % above its
    mesh's, and shortening the handles to hide that costs smoothness).
    ``check=False`` skips the OpenCASCADE measurements (validity, distances),
    which on big meshes cost about as much as the build.
    ``tangent_seams=False`` skips the tangent-seam fit (see topology.assemble).
    ``analytic=True``: a mesh all of whose triangles lie on planes, cylinders,
    cones, spheres and tori becomes one exact face per region
    (:func:`analytic_result`); any other mesh is built as without it.
    ``opencascade=False`` builds the records only (``shape`` None): no
    OpenCASCADE read, the report's figures from the records
    (:func:`_measure_records`); STEP is then written from the records
    (:mod:`steptext`), which is what a conversion needs.

    The faces are cubic for every patch size: each grid cell is a Bezier piece
    fixed by its own four edge curves, so nothing has to be lowered for patches
    one or two quads thick (a global interpolation would need that).
    The report's keys are listed in BuildResult.
    """
    def tell(stage, frac):
        if progress is not None:
            progress(stage, frac)

    if not isinstance(decomposition, Decomposition):
        raise MeshError("build_shape needs a Decomposition from freecad.quadpatch.core.decompose")
    degree = _checked_degree(degree)
    if memory_guard:
        check_cad_memory(len(decomposition.triangles))
    seconds = {}
    t0 = time.perf_counter()
    tell("geometry", 0.0)
    if analytic and degree == 3:
        result = analytic_result(decomposition)
        if result is not None:
            result.report["seconds"] = {"geometry": time.perf_counter() - t0}
            tell("geometry", 1.0)
            return result
    asm, scale = _fitted_assembly(decomposition, degree, keep_triangles, fit_volume, bool(tangent_seams))
    seconds["geometry"] = time.perf_counter() - t0
    tell("geometry", 1.0)

    report = _assembly_report(decomposition, asm, degree, scale)
    report["seconds"] = seconds
    if not opencascade:
        _measure_records(report, asm, decomposition)
        return BuildResult(shape=None, face_patch=asm.face_patch, report=report, face_triangle=asm.face_triangle,
                           assembly=asm)
    t0 = time.perf_counter()
    tell("brep", 0.0)
    shape = shape_from_brep_text(asm.text)
    seconds["brep"] = time.perf_counter() - t0
    tell("brep", 1.0)

    t0 = time.perf_counter()
    tell("check", 0.0)
    _measure(report, shape, asm, decomposition, check)
    report["valid_check"] = "opencascade" if check else None
    seconds["check"] = time.perf_counter() - t0
    tell("check", 1.0)
    return BuildResult(shape=shape, face_patch=asm.face_patch, report=report, face_triangle=asm.face_triangle,
                       assembly=asm)
