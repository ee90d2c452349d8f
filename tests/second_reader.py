"""Reads STEP files with a second, independent OpenCASCADE (cadquery-ocp, OCCT 8) and prints what it finds.

usage: VENV/bin/python second_reader.py STEP...   (one JSON line per file)
Per file: faces, shells, solids, valid (BRepCheck_Analyzer), closed (every shell), the default
(non-adaptive: what FreeCAD shows as Shape.Volume / Area / CenterOfMass) and adaptive (eps 1e-9) volume,
area and centre of mass, and the normal break (degrees) of every edge shared by two faces: the largest at
5 interior points, through each face's own curve-on-surface.  Run by tests/test_second_reader.py.
"""
import json
import math
import sys

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Curve2d, BRepAdaptor_Surface
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.BRepLProp import BRepLProp_SLProps
from OCP.GProp import GProp_GProps
from OCP.STEPControl import STEPControl_Reader
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_REVERSED, TopAbs_SHELL, TopAbs_SOLID
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopoDS import TopoDS
try:
    from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape as EdgeFaceMap
except ImportError:       # OCCT 8
    from OCP.collections import IndexedDataMap_TopoDS_Shape_List_TopoDS_Shape_TopTools_ShapeMapHasher as EdgeFaceMap
if not hasattr(TopoDS, "Edge"):
    TopoDS.Edge, TopoDS.Face, TopoDS.Shell = TopoDS.Edge_s, TopoDS.Face_s, TopoDS.Shell_s


def shapes(shape, kind):
    ex, out = TopExp_Explorer(shape, kind), []
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def normal(face, edge, t):
    uv = BRepAdaptor_Curve2d(edge, face).Value(t)
    p = BRepLProp_SLProps(BRepAdaptor_Surface(face), uv.X(), uv.Y(), 1, 1e-9)
    if not p.IsNormalDefined():
        return None
    n = np.array([p.Normal().X(), p.Normal().Y(), p.Normal().Z()])
    return -n if face.Orientation() == TopAbs_REVERSED else n


def breaks(shape):
    """(E,) float: per edge of two faces, the largest angle between their normals at 5 interior points."""
    m = EdgeFaceMap()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, m)
    out = []
    for i in range(1, m.Extent() + 1):
        faces = list(m.FindFromIndex(i))
        if len(faces) != 2:
            continue
        e = TopoDS.Edge(m.FindKey(i))
        if BRep_Tool.Degenerated_s(e):
            continue
        f1, f2 = TopoDS.Face(faces[0]), TopoDS.Face(faces[1])
        c = BRepAdaptor_Curve(e)
        a, b = c.FirstParameter(), c.LastParameter()
        worst = 0.0
        for k in range(1, 6):
            t = a + (b - a) * k / 6
            n1, n2 = normal(f1, e, t), normal(f2, e, t)
            if n1 is not None and n2 is not None:
                worst = max(worst, math.degrees(math.acos(max(-1.0, min(1.0, float(n1 @ n2))))))
        out.append(worst)
    return out


def props(fn, shape, eps=None):
    g = GProp_GProps()
    fn(shape, g) if eps is None else fn(shape, g, eps)
    c = g.CentreOfMass()
    return g.Mass(), [c.X(), c.Y(), c.Z()]


def read(path):
    r = STEPControl_Reader()
    r.ReadFile(path)
    r.TransferRoots()
    shape = r.OneShape()
    shells = shapes(shape, TopAbs_SHELL)
    out = {"faces": len(shapes(shape, TopAbs_FACE)), "shells": len(shells), "solids": len(shapes(shape, TopAbs_SOLID)),
           "valid": bool(BRepCheck_Analyzer(shape).IsValid()),
           "closed": bool(shells) and all(BRep_Tool.IsClosed_s(TopoDS.Shell(s)) for s in shells), "breaks": breaks(shape)}
    for key, fn in (("volume", BRepGProp.VolumeProperties_s), ("area", BRepGProp.SurfaceProperties_s)):
        out[key + "_default"], out[key + "_default_com"] = props(fn, shape)
        out[key + "_adaptive"], out[key + "_adaptive_com"] = props(fn, shape, 1e-9)
    return out


if __name__ == "__main__":
    for p in sys.argv[1:]:
        print(json.dumps(read(p)), flush=True)
