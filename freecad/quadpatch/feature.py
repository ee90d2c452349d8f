"""The parametric QuadPatch document object (``Part::FeaturePython``): App side only.

The feature keeps nothing but its properties: every recompute rebuilds the
decomposition and the B-spline shape from the linked mesh, so a saved document
holds only the source mesh, the parameters and the last results, and the proxy
itself has no state worth saving (see ``dumps``).

Why no GUI here: this module must work in freecadcmd, so it imports nothing
from ``gui`` (as FreeCAD's Draft keeps its proxies GUI-free).  The GUI side
joins in through :mod:`freecad.quadpatch.hooks`, which the workbench's
registration fills in (the background runner, the view provider of restored
features), and :func:`freecad.quadpatch.make.make_patches` attaches the view
provider of a new feature.

The parameter properties, their defaults, the macro keywords and the
preferences keys all come from :mod:`freecad.quadpatch.core.parameters`.

What a recompute says: a success one summary line (patches, coverage,
faces, closed, valid, seconds); a failure one line with the reason, kept in
Status, and an exception out of ``execute`` so that FreeCAD marks the feature
failed (its error overlay in the tree) -- without FreeCAD's traceback of it,
which would say the same again.  A cancel keeps the last result; callers
that wait for it (make_patches, the task panel) put the document back, else
FreeCAD marks the feature to be recomputed.
"""
import math
import time

from . import hooks
from .fcenv import load_freecad
from .core.model import MeshError, Params, plain_flag, plain_number, shown
from .core.parameters import BY_PROPERTY, CAD, CORE, DEGREES, METHODS, PREFERENCES, PARAMETERS as DECLARED

FreeCAD = load_freecad()
import Part  # noqa: E402  (must follow FreeCAD)

QT_TRANSLATE_NOOP = FreeCAD.Qt.QT_TRANSLATE_NOOP

TYPE = "QuadPatch"          # proxy Type, used to recognise our features
PROXY_VERSION = 1

# Property flags (App::PropertyType): results are read-only in the editor and
# are outputs, so writing them does not mark the feature for recompute.
_READ_ONLY, _HIDDEN, _OUTPUT = 1, 4, 8

#: (property, type, group, tooltip, default) per declared parameter.  Angles
#: are degrees in the document (FreeCAD's unit for App::PropertyAngle) and
#: radians in the core.
PARAMETERS = tuple((p.prop, p.property_type, p.property_group, QT_TRANSLATE_NOOP("App::Property", p.tooltip),
                    p.to_property(p.default)) for p in DECLARED)
PARAMETER_NAMES = tuple(p.prop for p in DECLARED)
ANGLE_NAMES = tuple(p.prop for p in DECLARED if p.kind == "angle")   # degrees here, radians in the core
__all__ = ["DEGREES", "METHODS", "PREFERENCES", "MeshError", "Params", "QuadPatchCancelled", "QuadPatchError", "QuadPatchFeature", "build",
           "is_quadpatch", "parameters", "preference_defaults", "set_parameters", "set_runner"]

RESULTS = (
    ("Patches", "App::PropertyInteger", QT_TRANSLATE_NOOP("App::Property", "Number of quadrangulated patches.")),
    ("Quads", "App::PropertyInteger", QT_TRANSLATE_NOOP("App::Property", "Number of quads in all patches.")),
    ("Coverage", "App::PropertyFloat",
     QT_TRANSLATE_NOOP("App::Property", "Share of the mesh triangles covered by patches, in percent.")),
    ("LeftoverTriangles", "App::PropertyInteger",
     QT_TRANSLATE_NOOP("App::Property", "Mesh triangles not covered by any patch.")),
    ("Faces", "App::PropertyInteger", QT_TRANSLATE_NOOP("App::Property", "Faces of the resulting shape.")),
    ("Closed", "App::PropertyBool", QT_TRANSLATE_NOOP("App::Property", "The shape is closed (no free edges).")),
    ("Valid", "App::PropertyBool", QT_TRANSLATE_NOOP("App::Property", "OpenCASCADE considers the shape valid.")),
    ("MaxGap", "App::PropertyFloat",
     QT_TRANSLATE_NOOP("App::Property", "Largest gap between neighbouring faces, in mm.")),
    ("MaxDeviation", "App::PropertyFloat",
     QT_TRANSLATE_NOOP("App::Property", "Largest distance from a mesh vertex to the surface, in mm.")),
    ("Status", "App::PropertyString",
     QT_TRANSLATE_NOOP("App::Property", "'OK', or why the last recompute produced no shape.")),
)
RESULT_NAMES = tuple(r[0] for r in RESULTS)
#: Hidden per-face and per-patch lists, for the colours and the patch inspector.
EXTRA_RESULTS = (
    ("FacePatch", QT_TRANSLATE_NOOP("App::Property", "Per face of Shape: its patch index, "
                                    "or -1 for a leftover triangle.")),
    ("PatchGrid", QT_TRANSLATE_NOOP("App::Property", "Per patch: its quad rows and columns, one after the other.")),
    ("TrianglePatch", QT_TRANSLATE_NOOP("App::Property", "Per mesh triangle: the patch covering it, or -1.")),
    ("FaceTriangle", QT_TRANSLATE_NOOP("App::Property", "Per face of Shape: the mesh triangle of a leftover "
                                       "triangle's face, or -1 for a patch.")),
    ("PatchColour", QT_TRANSLATE_NOOP("App::Property", "Per patch: its colour in the palette "
                                      "(touching patches differ).")),
)


# What a recompute reports in Status, without a traceback: bad input (MeshError
# is a ValueError) and a parameter the CAD layer refuses (ValueError).  The
# user cancelling (the GUI's Cancelled, or Esc on FreeCAD's own progress bar:
# FreeCADAbort) keeps the last result.
_USER_ERRORS = (ValueError,)
_CANCELS = (hooks.Cancelled,) + ((FreeCAD.Base.FreeCADAbort,) if hasattr(FreeCAD.Base, "FreeCADAbort") else ())


class QuadPatchError(MeshError):
    """make_patches could not build the feature; the message says why in one sentence."""


class QuadPatchCancelled(QuadPatchError):
    """The user cancelled make_patches' work: the document is as it was."""


def preference_defaults():
    """Default parameters: the user's preferences (Preferences -> QuadPatch) over the built-in ones.

    The keys are the property names; a word choice (Method) is stored as its
    index, as the preferences page's combo box always stored it.
    """
    grp = FreeCAD.ParamGet(PREFERENCES)
    return {p.prop: _preference(grp, p, p.to_property(p.default)) for p in DECLARED}


def _preference(grp, p, default):
    if p.stored_as_index:
        index = grp.GetInt(p.prop, p.choices.index(default))
        return p.choices[index] if 0 <= index < len(p.choices) else default
    if p.kind in ("angle", "float"):
        return grp.GetFloat(p.prop, default)
    if p.kind == "bool":
        return grp.GetBool(p.prop, default)
    return grp.GetInt(p.prop, default)


def _value(prop):
    # App::PropertyAngle reads back as a Quantity on some versions, a float on others.
    return getattr(prop, "Value", prop)


def parameters(obj):
    """The feature's parameters as a plain dict (property name -> value)."""
    return {name: _value(getattr(obj, name)) for name in PARAMETER_NAMES}


#: make_patches keyword -> property; angles given as keywords are radians like the core's Params.
_KEYWORDS = {p.name: p.prop for p in DECLARED}


def set_parameters(obj, values):
    """Write parameters (property names or core names such as q_max) without recomputing.

    Each value is checked for its kind first (QuadPatchError, never
    TypeError) and handed to FreeCAD as a plain Python value, so numpy
    scalars work and a bool or a string is refused where a number is due.
    Ranges are the core's to judge, at recompute (Status).
    """
    for key, value in values.items():
        name = _KEYWORDS.get(key, key)
        if name not in PARAMETER_NAMES:
            raise QuadPatchError(f"unknown QuadPatch parameter {shown(key)}; known: "
                                 f"{', '.join(sorted(set(_KEYWORDS) | set(PARAMETER_NAMES)))}")
        plain = _plain_property_value(key, BY_PROPERTY[name], value)
        try:
            setattr(obj, name, plain)
        except (TypeError, ValueError) as exc:
            raise QuadPatchError(f"parameter {key}={shown(value)} is refused: {exc}") from None


def _plain_kind(p, value):
    """(value as a plain Python value of the property's kind or None, the kind in words)."""
    ptype = p.property_type
    if ptype == "App::PropertyBool":
        return plain_flag(value), "True or False"
    if ptype == "App::PropertyEnumeration":
        return (str(value) if isinstance(value, str) else None), f"one of {', '.join(p.choices)}"
    whole = ptype == "App::PropertyInteger"
    return plain_number(value, whole=whole), ("a whole number" if whole else "a finite number")


def _plain_property_value(key, p, value):
    """value for property ``p.prop`` as FreeCAD wants it (degrees for a radian keyword), or QuadPatchError."""
    plain, kind = _plain_kind(p, value)
    if plain is None:
        raise QuadPatchError(f"parameter {key}={shown(value)} is refused: it must be {kind}")
    if p.kind == "angle" and key != p.prop:
        plain = math.degrees(plain)   # keyword arguments follow the core: radians
    if p.kind == "angle" and abs(plain) > 360:
        # App::PropertyAngle would clamp it to 360 degrees without a word.
        raise QuadPatchError(f"parameter {key}={shown(value)} is refused: it must be within 360 degrees (2*pi)")
    return plain


def is_quadpatch(obj):
    return getattr(getattr(obj, "Proxy", None), "Type", None) == TYPE


class QuadPatchFeature:
    """Proxy of a QuadPatch feature: the properties and ``execute``."""

    Type = TYPE

    def __init__(self, obj):
        obj.Proxy = self
        self.ensure_properties(obj)

    @staticmethod
    def ensure_properties(obj):
        """Add missing properties; also run on restore so older documents gain new ones."""
        present = set(obj.PropertiesList)
        obj.setEditorMode("Placement", _READ_ONLY)    # it follows the source mesh's (see execute)
        if "Source" not in present:
            obj.addProperty("App::PropertyLink", "Source", "Base",
                            QT_TRANSLATE_NOOP("App::Property", "The mesh to decompose; it is never modified."))
        for name, ptype, group, tip, default in PARAMETERS:
            if name in present:
                continue
            obj.addProperty(ptype, name, group, tip)
            if ptype == "App::PropertyEnumeration":
                setattr(obj, name, list(BY_PROPERTY[name].choices))
            setattr(obj, name, default)
        for name, ptype, tip in RESULTS:
            if name not in present:
                obj.addProperty(ptype, name, "Result", tip, _READ_ONLY | _OUTPUT)
        for name, tip in EXTRA_RESULTS:
            if name not in present:
                obj.addProperty("App::PropertyIntegerList", name, "Result", tip, _READ_ONLY | _HIDDEN | _OUTPUT)

    def execute(self, obj):
        restore_error_output()          # in case a recompute ended without telling us
        started = time.monotonic()
        try:
            shape, results, extra = build(obj)
        except _CANCELS:
            _cancelled(obj)
            return
        except _USER_ERRORS as err:
            _fail(obj, str(err))
            return
        # The feature sits where its mesh is: while recomputing, FreeCAD gives
        # the stored shape the feature's own Placement.
        obj.Placement = shape.Placement
        _store(obj, shape, results, extra)
        FreeCAD.Console.PrintMessage(f"QuadPatch {obj.Label}: {summary(obj)}, "
                                     f"{time.monotonic() - started:.1f} s\n")

    def onDocumentRestored(self, obj):
        self.ensure_properties(obj)
        for hook in hooks.on_restored:     # the GUI's, if it is up: our view provider
            hook(obj)

    # Only JSON-safe state: FreeCAD 0.20 calls __getstate__/__setstate__,
    # 0.21 and later dumps/loads.
    def dumps(self):
        return {"type": TYPE, "version": PROXY_VERSION}

    def loads(self, state):
        return None      # nothing to restore: the properties are the state

    __getstate__ = dumps
    __setstate__ = loads


def _store(obj, shape, results, extra):
    """Write the results; ``extra`` holds the per-face and per-patch lists (EXTRA_RESULTS)."""
    for name in RESULT_NAMES:
        setattr(obj, name, results[name])
    for name in ("PatchGrid", "TrianglePatch", "FaceTriangle", "PatchColour"):
        setattr(obj, name, [int(i) for i in extra.get(name, ())])
    # FacePatch after Shape: the view provider colours the faces when FacePatch
    # changes, by then the view shows the new shape's faces (colours set
    # earlier would be dropped for not matching the old face count).
    obj.Shape = shape
    obj.FacePatch = [int(i) for i in extra.get("FacePatch", ())]


def summary(obj):
    """The results in one line, as the report view and the task panel show them."""
    def yes(flag):
        return "yes" if flag else "no"
    return (f"{obj.Patches} patches, {obj.Quads} quads, coverage {obj.Coverage:.2f} %, "
            f"{obj.LeftoverTriangles} triangles left over, {obj.Faces} faces, closed: {yes(obj.Closed)}, "
            f"valid: {yes(obj.Valid)}, max gap {obj.MaxGap:.3g} mm, max deviation {obj.MaxDeviation:.3g} mm")


class FeatureFailed(RuntimeError):
    """Raised out of execute so that FreeCAD marks the feature as failed (its error overlay in the tree)."""


_FAILED = {**dict.fromkeys(RESULT_NAMES, 0), "Closed": False, "Valid": False, "Coverage": 0.0, "MaxGap": 0.0,
           "MaxDeviation": 0.0}


def _fail(obj, message):
    """An expected failure: empty shape, the reason in Status, one report line, FreeCAD's error mark."""
    _store(obj, Part.Shape(), {**_FAILED, "Status": message}, {})
    if _key(obj) in _QUIET:          # the caller (make_patches) reports it, once, and removes the feature
        return
    _raise_failed(obj, message, FreeCAD.Console.PrintError)


#: FreeCAD 1.0 and later print "Label: reason" for a failed recompute themselves.
_FREECAD_NAMES_FAILURES = int(FreeCAD.Version()[0]) >= 1


def _raise_failed(obj, message, say):
    """One report line (FreeCAD's own from 1.0 on), then FreeCAD's failure mark on obj, without a traceback."""
    if not _FREECAD_NAMES_FAILURES:
        say(f"QuadPatch {obj.Label}: {message}\n")
    # FreeCAD reports an exception leaving execute with its traceback, which
    # would say the same again: error output pauses until this recompute is
    # over (restore_error_output, from the document observer).
    _mute_error_output()
    raise FeatureFailed(message)


#: (document, object) names: failures that make_patches reports itself,
#: cancels a caller waits for (make_patches, the task panel's Apply), and
#: recomputes the user cancelled that no caller has taken note of yet.
_QUIET, _WAITED, _CANCELLED = set(), set(), set()


def _key(obj):
    return (obj.Document.Name, obj.Name)


class quiet_failures:
    """Context: obj's cancels (and with ``failures``, its failures) are reported by the caller, not by execute.

    The caller asks :func:`take_cancelled` afterwards and puts the document
    back as it was.
    """

    def __init__(self, obj, failures=True):
        self.key, self.failures = _key(obj), failures

    def __enter__(self):
        _WAITED.add(self.key)
        if self.failures:
            _QUIET.add(self.key)
        return self

    def __exit__(self, *exc):
        _WAITED.discard(self.key)
        _QUIET.discard(self.key)
        restore_error_output()
        return False


def _cancelled(obj):
    """The user cancelled: shape and results stay those of the last finished build.

    A caller waiting for it (make_patches, Apply) puts the document back;
    else FreeCAD marks the feature failed, so that it stays to be recomputed.
    """
    if _key(obj) in _WAITED:
        _CANCELLED.add(_key(obj))
        return
    _raise_failed(obj, "cancelled by the user; it still shows its last result, recompute to rebuild",
                  FreeCAD.Console.PrintWarning)


def take_cancelled(obj):
    """Whether obj's last recompute was cancelled (and forget it)."""
    key = _key(obj)
    was = key in _CANCELLED
    _CANCELLED.discard(key)
    return was


_MUTED = {}      # console observer -> its error output's status before _mute_error_output


def _observers():
    console = FreeCAD.Console
    names = console.GetObservers() if hasattr(console, "GetObservers") else \
        ("Console", "ReportOutput", "StatusBar", "ConsoleLog", "MessageBox", "NotificationArea")
    return [n for n in names if console.GetStatus(n, "Err") is not None]


def _mute_error_output():
    if _MUTED:
        return
    for name in _observers():
        _MUTED[name] = bool(FreeCAD.Console.GetStatus(name, "Err"))
        FreeCAD.Console.SetStatus(name, "Err", False)


def restore_error_output(*_ignored):
    """Error output as it was before a failed execute paused it (idempotent)."""
    while _MUTED:
        name, status = _MUTED.popitem()
        FreeCAD.Console.SetStatus(name, "Err", status)


class _RecomputeObserver:
    """Ends the error-output pause of a failed execute once its recompute is over."""

    slotRecomputedDocument = staticmethod(restore_error_output)
    slotRecomputedObject = staticmethod(restore_error_output)


_OBSERVER = _RecomputeObserver()
FreeCAD.addDocumentObserver(_OBSERVER)


class StageProgress:
    """FreeCAD's progress bar for the layers' progress(stage, fraction) reports.

    Each stage gets its own indicator, so the status bar names what is being
    done.  Must be driven from the main thread; ``show`` raises FreeCADAbort
    when the user pressed Esc and confirmed.
    """

    STEPS = 100

    def __init__(self, label, size=0):
        self.label = label
        self.size = size              # mesh triangles: how big the work is, for an estimate
        self.stage, self.done, self.bar = None, 0, None

    def show(self, stage, fraction):
        if stage is None:
            return
        if stage != self.stage:
            self.close()
            self.stage, self.done = stage, 0
            self.bar = FreeCAD.Base.ProgressIndicator()
            self.bar.start(f"QuadPatch {self.label}: {stage}...", self.STEPS)
        target = min(self.STEPS, max(0, int(float(fraction) * self.STEPS)))
        while self.done < target:
            self.bar.next(True)
            self.done += 1

    def close(self):
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def _on_this_thread(compute, bar):
    return compute(bar.show)


def set_runner(runner=None):
    """Run every recompute's work through ``runner(compute, bar)`` from now on (None: on this thread)."""
    hooks.runner = runner


def _run(compute, label, size=0):
    """compute(progress) with a progress bar, through the GUI's runner if it set one (see hooks)."""
    bar = StageProgress(label, size)
    try:
        return (hooks.runner or _on_this_thread)(compute, bar)
    finally:
        bar.close()


def build(obj):
    """Run the core and CAD layers on the linked mesh: (shape, result values, EXTRA_RESULTS lists).

    Raises MeshError (one sentence) for anything the user can fix.
    """
    from .core import decompose
    from .cad import build_shape, check_cad_memory

    source = _checked_source(obj.Source)
    params, cad = _layer_arguments(parameters(obj))
    vertices, triangles = source_arrays(source)
    check_cad_memory(len(triangles))     # before the work, as run_convert does

    def compute(progress):
        # Only numpy and new Part shapes in here: it may run on a worker thread.
        dec = decompose(vertices, triangles, params=params, progress=progress)
        return dec, build_shape(dec, **cad, progress=progress, memory_guard=False)

    dec, res = _run(compute, obj.Label, len(triangles))
    res.shape.Placement = source.Placement    # built in the mesh's own coordinates
    extra = _extra_results(dec, res.face_patch, getattr(res, "face_triangle", ()))
    return res.shape, _results(dec, res.report), extra


def _extra_results(dec, face_patch, face_triangle):
    """The EXTRA_RESULTS lists of a decomposition and its shape's face_patch and face_triangle (len(faces),)."""
    import numpy as np
    from .colours import colour_indices, patch_neighbours
    grid = [int(n) for p in dec.patches for n in p.shape]
    triangle_patch = np.full(len(dec.triangles), -1, dtype=np.int64)
    for k, p in enumerate(dec.patches):
        triangle_patch[p.triangles] = k
    return {"FacePatch": face_patch, "PatchGrid": grid, "TrianglePatch": triangle_patch.tolist(),
            "FaceTriangle": list(face_triangle),
            "PatchColour": colour_indices(patch_neighbours(dec.patches))}


def _checked_source(source):
    if source is None:
        raise MeshError("no source mesh is linked (property Source is empty)")
    if not source.isDerivedFrom("Mesh::Feature"):
        raise MeshError(f"the source {source.Label!r} is not a mesh object")
    return source


def _layer_arguments(values):
    """(validated Params, build_shape keywords) from the properties' values."""
    for p in DECLARED:
        if p.property_type == "App::PropertyEnumeration" and values[p.prop] not in p.choices:
            raise MeshError(f"parameter {p.prop} must be one of {', '.join(p.choices)}")
    params = Params(**{p.name: p.from_property(values[p.prop]) for p in CORE}).validated()
    return params, {p.name: p.from_property(values[p.prop]) for p in CAD}


def _results(dec, report):
    """The Result properties' values of a decomposition and its shape's report."""
    total = len(dec.triangles)
    covered = total - len(dec.leftover_triangles)
    return {
        "Patches": len(dec.patches),
        "Quads": sum(p.quads for p in dec.patches),
        "Coverage": round(100.0 * covered / total, 2) if total else 0.0,
        "LeftoverTriangles": len(dec.leftover_triangles),
        "Faces": int(report["faces"]),
        "Closed": bool(report["closed"]),
        "Valid": bool(report["valid"]),
        "MaxGap": float(report["max_gap"]),
        "MaxDeviation": float(report["max_vertex_distance"]),
        "Status": "OK",
    }


def source_arrays(source):
    """(vertices, triangles) of a Mesh::Feature in its own coordinates, its Placement not applied.

    The vertices are the exact ones the QuadPatch importer kept (float64)
    while they still match the mesh, else the mesh's float32 points.  Why
    its own coordinates: far from the origin only they carry every digit
    (the Placement holds the offset in double precision), and the shape,
    given the mesh's Placement, lands exactly where the mesh is.
    """
    from .meshio import mesh_to_arrays
    from .exactmesh import exact_local_vertices, local_mesh
    vertices, triangles = mesh_to_arrays(local_mesh(source))
    exact = exact_local_vertices(source, vertices)
    return (vertices if exact is None else exact), triangles
