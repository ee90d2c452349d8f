"""The workbench in a real FreeCAD: GUI under xvfb-run, and freecadcmd, installed the ways users install it.

Each run starts FreeCAD with a throw-away HOME (so the user's own FreeCAD
settings and Mod/ folder are neither used nor touched), drives it with a macro
from tests/gui_macros/ and judges the JSON the macro writes.  A run fails if
FreeCAD exits non-zero or prints a Python traceback.
"""
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np

from freecad.quadpatch.core.parameters import PARAMETERS
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
MACROS = os.path.join(HERE, "gui_macros")
FREECAD = shutil.which("freecad")
FREECADCMD = shutil.which("freecadcmd")
XVFB = shutil.which("xvfb-run")

needs_gui = pytest.mark.skipif(not (FREECAD and XVFB), reason="needs the freecad GUI and xvfb-run")
needs_cmd = pytest.mark.skipif(not FREECADCMD, reason="needs freecadcmd")

# The copy a user makes into Mod/ (everything FreeCAD and the package need).
INSTALLED = ("Init.py", "InitGui.py", "package.xml", "resources", "freecad")


def user_mod_dir(home):
    """FreeCAD's per-user Mod/ folder for this HOME (0.20 builds differ: ~/.FreeCAD or ~/.local/share)."""
    code = ("import sys; sys.path.insert(0, %r); from freecad.quadpatch.fcenv import load_freecad; "
            "print(load_freecad().getUserAppDataDir())" % REPO)
    out = subprocess.run([sys.executable, "-c", code], env=clean_env(home), capture_output=True, text=True,
                         check=True).stdout.strip().splitlines()[-1]
    return os.path.join(out, "Mod")


def clean_env(home, **extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("XDG_", "PYTHON", "FREECAD", "QUADPATCH"))}
    env.update(HOME=str(home), QTWEBENGINE_CHROMIUM_FLAGS="--no-sandbox", QUADPATCH_GUI_MACROS=MACROS)
    env.update({k: str(v) for k, v in extra.items()})
    return env


def install(home, how):
    """Install QuadPatch for a FreeCAD run with this HOME: "linked" or "copied" into Mod/,
    "namespace" (on the Python path), "after-early-import" (see below), or several joined by "+".
    Returns arguments to append to FreeCAD's command line."""
    args = []
    for way in how.split("+"):
        args += _install(home, way) or []
    return args


def _copy_to(mod):
    os.makedirs(mod)
    for name in INSTALLED:
        src = os.path.join(REPO, name)
        if os.path.isdir(src):
            shutil.copytree(src, os.path.join(mod, name), ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(src, mod)


def _install(home, how):
    if how == "after-early-import":
        # Another add-on imports FreeCAD's "freecad" package before QuadPatch's
        # folder is on sys.path (user Mod/ folders run before -M ones), so the
        # package's __path__ misses QuadPatch unless Init.py adds it.
        early = os.path.join(user_mod_dir(home), "EarlyImport")
        os.makedirs(early)
        with open(os.path.join(early, "Init.py"), "w") as f:
            f.write("import freecad\n")
        mod = os.path.join(str(home), "elsewhere", "QuadPatch")
        _copy_to(mod)
        return ["-M", mod]
    if how == "namespace":
        # freecad/quadpatch found on the Python path, as after a pip install.
        # Not PYTHONPATH: FreeCAD's GUI clears it on Linux.  A .pth file in
        # the user's site-packages is what "pip install --user -e" writes.
        code = "import site; print(site.getusersitepackages())"
        site = subprocess.run([sys.executable, "-c", code], env=clean_env(home), capture_output=True, text=True,
                              check=True).stdout.strip()
        os.makedirs(site, exist_ok=True)
        with open(os.path.join(site, "quadpatch-dev.pth"), "w") as f:
            f.write(REPO + "\n")
        return
    mod = os.path.join(user_mod_dir(home), "QuadPatch")
    os.makedirs(os.path.dirname(mod), exist_ok=True)
    if how == "linked":
        os.symlink(REPO, mod)
    else:                           # copied
        _copy_to(mod)


def run(cmd, home, out, extra, timeout=240):
    env = clean_env(home, QUADPATCH_GUI_OUT=out, **extra)
    proc = subprocess.run(cmd, env=env, cwd=str(out), capture_output=True, text=True, timeout=timeout)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"FreeCAD exited with {proc.returncode}:\n{text[-3000:]}"
    assert "Traceback" not in text, text[-3000:]
    assert "During initialization the error" not in text, text[-3000:]
    return text


def run_gui(tmp_path, how, mode, **extra):
    home, out = tmp_path / "home", tmp_path / "out"
    home.mkdir()
    out.mkdir()
    install(home, how)
    if extra.pop("app_document", False) and FREECADCMD:
        # A document made without the GUI, for the session to open.
        run([FREECADCMD, os.path.join(MACROS, "app_session.py")], home, out, {})
        extra["QUADPATCH_APP_DOC"] = str(out / "app.FCStd")
    extra["QUADPATCH_GUI_MODE"] = mode
    cmd = [XVFB, "-a", "-s", "-screen 0 1280x1024x24", FREECAD, os.path.join(MACROS, "gui_session.py")]
    run(cmd, home, out, extra)
    with open(out / "result.json") as f:
        result = json.load(f)
    assert "error" not in result, result["error"]
    assert "Traceback" not in result["report_view"], result["report_view"]
    return result


def read_png(path):
    """(height, width, channels) uint8 array of an 8-bit RGB/RGBA PNG, without any imaging library."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG file"
    pos, idat = 8, b""
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    assert depth == 8 and colour in (2, 6), (depth, colour)
    bpp = 3 if colour == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(height, width, bpp)


COMMANDS = ["QuadPatch_Decompose", "QuadPatch_Export", "QuadPatch_Help", "QuadPatch_ImportExact",
            "QuadPatch_InspectPatch", "QuadPatch_ShowAllPatches"]
SELECTION_GREEN, PRESELECTION_YELLOW = (0.1, 0.8, 0.1), (0.88, 0.88, 0.2)
BACKGROUND_BLUE_GREY = (0.59, 0.66, 0.78)      # FreeCAD's default background, its light end


def close(colour_a, colour_b, tol):
    return all(abs(x - y) <= tol for x, y in zip(colour_a[:3], colour_b[:3]))


def assert_editors_follow_the_declaration(editors):
    """Each declared parameter has an editor of its kind, with the declared range or choices and a tooltip."""
    from freecad.quadpatch.core.parameters import PARAMETERS
    assert sorted(editors) == sorted(p.prop for p in PARAMETERS)
    for p in PARAMETERS:
        e = editors[p.prop]
        assert e["tooltip"], p.prop
        if p.kind == "choice":
            assert e["type"] == "QComboBox" and e["choices"] == [str(c) for c in p.choices], (p.prop, e)
        elif p.kind == "bool":
            assert e["type"] == "QCheckBox", (p.prop, e)
        else:
            low, high, _step = p.editor_range()
            assert e["type"] == ("QSpinBox" if p.kind == "int" else "QDoubleSpinBox"), (p.prop, e)
            assert (e["minimum"], e["maximum"]) == (low, high), (p.prop, e)
            assert p.minimum is None or p.in_range(p.from_property(e["minimum"])), (p.prop, e)


@needs_gui
def test_gui_session_linked_into_mod(tmp_path):
    r = run_gui(tmp_path, "linked", "full", app_document=True)
    assert r["steps"][-1] == "preferences", r["steps"]

    reg = r["registration"]
    assert reg["workbenches"] == ["QuadPatchWorkbench"] and reg["active"] == "QuadPatchWorkbench"
    assert reg["register_again"] is False and reg["modules"] == ["freecad.quadpatch.init_gui"]
    assert reg["commands"] == COMMANDS and reg["toolbar"]

    d = r["decompose"]
    assert d["command_inactive_without_mesh"] and d["command_active_with_mesh"]
    # The folded mesh (standin.folded_mesh) gives several patches and a few leftover triangles.
    assert d["features"] == 1 and d["status"] == "OK" and d["patches"] >= 2 and d["leftover"] >= 1
    assert d["new_undo"] == ["Decompose mesh into patches"], "the command must be one transaction"
    assert d["source_hidden"] and d["mesh_unchanged"] and d["children"] == ["Grid"]
    assert d["icon_exists"] and d["icon"].endswith("QuadPatchFeature.svg")
    # One colour per face from the one scheme (freecad.quadpatch.colours, the PNG's too): leftover
    # triangles light grey, patches from the palette, touching patches in different colours.
    from freecad.quadpatch import colours
    assert d["faces"] == len(d["face_patch"]) == len(d["colours"]) > 0
    assert np.allclose(d["colours"], d["expected_colours"], atol=1e-6)
    assert np.allclose([c[:3] for c in d["colours"]], colours.face_rgb(d["face_patch"], d["patch_colour"]), atol=1e-6)
    for k, c in zip(d["face_patch"], d["colours"]):
        if k < 0:
            assert max(c[:3]) - min(c[:3]) < 0.05 and min(c[:3]) > 0.6, c        # light grey
    touching_patches = [(d["face_patch"][a], d["face_patch"][b]) for a, b in d["touching"]]
    touching_patches = [(a, b) for a, b in touching_patches if a >= 0 and b >= 0 and a != b]
    assert touching_patches, "the folded mesh's patches touch along the fold"
    for a, b in touching_patches:
        assert d["colours"][d["face_patch"].index(a)] != d["colours"][d["face_patch"].index(b)], (a, b)
    assert colours.LEGEND in d["legend"], "the status bar says what the colours mean"

    img = read_png(r["image"]["path"])
    rgb = img[:, :, :3].astype(int)
    background = (rgb > 245).all(axis=2)
    assert background.mean() < 0.95, "the 3D view image is blank"
    saturated = rgb.max(axis=2) - rgb.min(axis=2) > 60
    assert saturated.sum() > 500, "no patch colour visible in the 3D view"
    greenish = (rgb[:, :, 1] > rgb[:, :, 0] + 40) & (rgb[:, :, 1] > rgb[:, :, 2] + 40)
    assert greenish.sum() < 0.01 * saturated.sum(), "nothing shown in FreeCAD's selection green"
    grey = (rgb.max(axis=2) - rgb.min(axis=2) < 12) & (rgb.min(axis=2) > 120) & ~background
    assert grey.sum() > 20, "leftover triangles not light grey in the 3D view"

    assert_undo_task_panel_and_reopen(r, d)

    if FREECADCMD:
        a = r["app_document"]
        assert a["view_proxy"] == "ViewProviderQuadPatch" and a["status"] == "OK"
        assert a["faces"] == len(a["colours"]) == len(a["face_patch"]) > 1, "coloured per face"

    e = r["export"]
    assert e["active"] and e["ok"] and e["size"] > 1000

    b = r["bad_mesh"]
    # Dialogs: the bad mesh's, and (ux_session) the export refused for a feature without surfaces.
    assert [x["step"] for x in r["dialogs"]] == ["export", "bad_mesh", "decompose_new"], r["dialogs"]
    assert len(b["dialogs"]) == 1 and "no triangles" in b["dialogs"][0]["text"]
    assert b["objects_unchanged"] and b["empty_visible"]
    assert "no triangles" in r["report_view"]
    m = r["mixed"]
    assert m["sources"] == ["Grid2"] and m["undo"] == ["Decompose mesh into patches"]
    assert len(m["dialogs"]) == 1 and "Empty: the mesh has no triangles" in m["dialogs"][0]["text"]

    g = r["background"]
    assert g["value"] == 42 and g["raised"] == "bad on purpose"
    assert g["ticks_while_working"] >= 1, "the GUI processed no events while the worker ran"

    assert_usability(r)

    p = r["preferences"]
    assert "error" not in p, p["error"]
    assert "QuadPatch" in p["groups"]
    assert p["widgets"] == DECLARED_PROPERTIES
    assert p["saved_qmax"] == 70.0 and p["new_feature_qmax"] == 70.0
    assert_editors_follow_the_declaration(p["editors"])
    assert p["editors"]["Degree"]["choices"] == ["1", "3"], "Degree is a 1/3 choice, not a number field"


#: Every declared parameter's property, as the preferences page and the task panel must show them.
DECLARED_PROPERTIES = sorted(p.prop for p in PARAMETERS)


def assert_undo_task_panel_and_reopen(r, d):
    """Undo and redo, the task panel's Apply, Cancel and OK, a saved document reopened (d: the decompose step)."""
    u = r["undo"]
    assert u["changed"]["faces"] == d["patches"] == len(u["changed"]["colours"])
    assert u["undone"]["faces"] == d["faces"] and np.allclose(u["undone"]["colours"], d["colours"])
    assert u["undone_keep"] is True
    assert u["after_undo_all"] == ["Grid"], "undoing the command removes the feature"
    assert u["mesh_visible_after_undo"] and u["mesh_hidden_after_redo"]
    assert u["redone"] and u["redone_faces"] == d["faces"]

    t = r["task_panel"]
    assert t["opened"]
    assert sorted(t["shown"]) == DECLARED_PROPERTIES
    assert all(w["tooltip"] for w in t["shown"].values())
    assert_editors_follow_the_declaration(t["shown"])
    assert t["shown"]["LeftoverPrice"]["value"] == 0.4 and t["shown"]["LeftoverPrice"]["minimum"] > 0
    assert t["shown"]["PhiFloor"]["value"] == 120.0
    assert t["applied"]["faces"] == d["patches"] and t["applied"]["qmax"] == 60.0
    assert f"{d['patches']} patches" in t["applied"]["text"], "Apply shows the new numbers"
    assert "max deviation" in t["applied"]["text"] and "coverage" in t["applied"]["text"] and "%" in t["applied"]["text"]
    assert t["applied"]["wraps"], "the numbers wrap in the narrow combo view instead of being cut off"
    assert t["cancelled"] == {"params_restored": True, "faces": d["faces"], "dialog_closed": True}
    assert t["accepted"] == {"degree": 1, "status": "OK", "dialog_closed": True}
    assert t["undo_after_ok"] == ["Edit QuadPatch parameters"]

    o = r["reopen"]
    assert (o["proxy"], o["view_proxy"]) == ("QuadPatchFeature", "ViewProviderQuadPatch")
    assert o["degree"] == 1 and o["faces"] == d["faces"]
    assert len(o["colours"]) == o["faces"]
    assert all(close(a, b, 1 / 255 + 1e-6) for a, b in zip(o["colours"], d["colours"])), "colours survive a reopen"
    assert o["recomputed"]["faces"] == d["patches"] == len(o["recomputed"]["colours"])


def assert_usability(r):
    """A failed feature, a second decompose, export, zebra, patch inspection, editors, help (ux_session.py)."""
    f = r["failure"]["failed"]
    assert "Invalid" in f["state"] and not f["valid"], "FreeCAD marks a failed feature (its tree overlay)"
    assert "min_polygon_quads" in f["status"] and f["status_string"] == f["status"] and f["null_shape"]
    assert f["source_visible"], "a failed feature shows its mesh again"
    said = [line for line in f["lines"] if "min_polygon_quads" in line]
    assert len(said) == 1 and "Grid4 patches" in said[0], f["lines"]     # each failure once
    assert not any("Traceback" in line or "<class" in line or "Exception" in line for line in f["lines"])
    m = r["failure"]["mended"]
    assert m["state"] == ["Up-to-date"] and m["status"] == "OK" and not m["source_visible"]
    assert len(m["lines"]) == 1 and all(w in m["lines"][0] for w in ("patches", "coverage", "faces", "closed",
                                                                       "valid", " s")), m["lines"]
    t = r["decompose_twice"]
    assert t["same_objects"] and t["same_undo"] and t["selected"] == [t["feature"]]
    assert len(t["lines"]) == 1 and "already has" in t["lines"][0]
    n = r["decompose_new"]
    assert len(n["lines"]) == 1 and "patches" in n["lines"][0] and "coverage" in n["lines"][0], n["lines"]

    e = r["export_ux"]
    assert e["refused"]["file_dialogs"] == [] and len(e["refused"]["messages"]) == 1, "refused before the dialog"
    assert "no surfaces" in e["refused"]["messages"][0]
    assert e["written"]["file_dialogs"] == ["QuadPatchExportDialog"]
    assert e["written"]["iges"] and not e["written"]["bare"] and not e["written"]["step"], "the filter's extension"

    z = r["zebra"]
    assert z["property"] and z["children_on"] == z["children_off"] + 1
    on = read_png(z["on"])[:, :, :3].astype(int)
    shape = (on < 245).any(axis=2)
    grey = (on.max(axis=2) - on.min(axis=2) < 10) & shape
    assert grey.sum() > 0.95 * shape.sum(), "zebra: neutral grey"
    assert (grey & (on.max(axis=2) < 80)).sum() > 200 and (grey & (on.min(axis=2) > 150)).sum() > 200, "stripes"
    off = read_png(z["off"])[:, :, :3].astype(int)
    assert (off.max(axis=2) - off.min(axis=2) > 60).sum() > 500, "patch colours back without zebra"

    i = r["inspect"]
    rows, columns = i["grid"]
    assert f"patch 0, {rows} x {columns} quads ({rows * columns} quads)" in i["patch_text"]
    assert f"covers {2 * rows * columns} mesh triangles" in i["patch_text"]
    assert "leftover triangle #" in i["leftover_text"] and i["cleared"] == "", "the field follows the selection"
    assert i["command_active"] and i["inspected"]["opaque"] == [i["patch_face"]] and i["inspected"]["faded"] >= 1
    assert i["inspected"]["in_scene"] and i["inspected"]["grid_lines"] == rows + 1 + columns + 1
    assert i["after_show_all"] == {"faded": 0, "overlay": False}

    ed = r["editors"]
    assert ed["labels"]["Qmax"] == "Largest quad quality Q (Qmax)" and "(\u03c6min)" in ed["labels"]["PhiMin"]
    for prop, words in ed["labels"].items():        # words, not property names such as MinPolygonQuads
        assert not re.search(r"[a-z][A-Z]|[A-Z][a-z]+[A-Z]", words.split(" (")[0]), words
    assert ed["groups"] == ["Pairing triangles into quads", "Patches", "Improved method only", "CAD surfaces"]
    assert ed["suffixes"]["Qmax"] == "\u00b0" and ed["suffixes"]["MinPatchQuads"] == " quads"
    for tip in ed["tooltips"].values():
        assert "Bénière, G. Subsol, W. Puech, G. Gesquière, F. Le Breton" in tip and "SciTePress, 2010" in tip
        assert "quadrangulated patches" in tip
    improved_only = {"LeftoverPrice", "PhiFloor"}
    assert {k for k, on in ed["enabled_paper"].items() if not on} == improved_only
    assert all(ed["enabled_improved"].values())
    assert "max deviation" in ed["results"] and "%" in ed["results"]

    h = r["help"]
    assert h["exists"] and h["target"].endswith(os.path.join("docs", "reference.md"))
    assert "QuadPatch help" in h["menu"] and "Inspect patch..." in h["menu"]
    from freecad.quadpatch.colours import LEFTOVER, PALETTE
    for c in PALETTE + (LEFTOVER,):
        assert not close(c, SELECTION_GREEN, 0.25) and not close(c, PRESELECTION_YELLOW, 0.25), c
        assert not close(c, BACKGROUND_BLUE_GREY, 0.15), c
    assert min(max(abs(x - y) for x, y in zip(a, b)) for k, a in enumerate(PALETTE) for b in PALETTE[k + 1:]) > 0.2


@needs_gui
def test_gui_cancel_stops_at_once_and_leaves_the_document_as_it_was(tmp_path):
    """Esc (a real key event) and the Cancel button while the work is in one long step without reports."""
    r = run_gui(tmp_path, "linked", "cancel")
    for step in ("cancel_escape", "cancel_button"):
        c = r[step]
        assert c["pressed"] and not c["work_finished_before_return"], "the command waited for the work"
        assert c["same_document"], (c["before"], c["after"])      # objects, undo names, visibility, state
        assert c["report_lines"] == [c["report_lines"][0]] and "cancelled" in c["report_lines"][0]
        assert not any("Exception" in line or "abort" in line for line in c["report_lines"])
        assert c["bar_samples"] >= 1 and c["first_bar_after"] is not None, "the bar shows while the work runs"
        assert c["freecad_bar_widths"] in ([], [0]), "FreeCAD's own empty bar stays out of sight"
    a = r["cancel_apply"]
    assert a["pressed"] and not a["work_finished_before_return"]
    assert a["params_restored"] and a["faces"] == a["faces_before"] and a["status"] == "OK" and a["panel_open"]
    assert all(a["same_while_open"][k] for k in ("objects", "visible", "touched", "invalid"))
    assert a["same_document"], (a["before"], a["after"])
    assert a["editor_qmax"] == 60.0 and "cancelled" in a["panel_text"]
    assert len(a["report_lines"]) == 1 and "cancelled" in a["report_lines"][0]
    p = r["cancel_recompute"]
    assert p["pressed"] and not p["work_finished_before_return"] and p["faces_unchanged"]
    assert p["touched_after"] and p["invalid_after"], "a cancelled recompute stays to be done, marked by FreeCAD"
    assert p["rebuilt_status"] == "OK" and p["qmax"] == 50.0
    said = [line for line in p["report_lines"] if "Grid patches" in line]
    assert "cancelled" in said[0] and len(said) == 2, said    # the cancel, then the rebuild's summary
    bars = r["cancel_fill"]["values"]
    assert max(bars) > min(bars), "the bar fills within a stage"


@needs_gui
@pytest.mark.parametrize("how", ["namespace", "namespace+copied"])
def test_gui_registers_once_as_a_namespace_package(tmp_path, how):
    r = run_gui(tmp_path, how, "registration")
    reg = r["registration"]
    assert reg["workbenches"] == ["QuadPatchWorkbench"] and reg["active"] == "QuadPatchWorkbench"
    assert reg["register_again"] is False and reg["modules"] == ["freecad.quadpatch.init_gui"]
    if how == "namespace":
        assert os.path.realpath(reg["init_gui_file"]).startswith(REPO)
    assert reg["commands"] == COMMANDS and reg["toolbar"]


@needs_cmd
@pytest.mark.parametrize("how", ["copied", "namespace", "after-early-import"])
def test_freecadcmd_builds_saves_and_reopens(tmp_path, how):
    home, out = tmp_path / "home", tmp_path / "out"
    home.mkdir()
    out.mkdir()
    args = install(home, how)    # after the script: freecadcmd 0.20 crashes on options before it
    run([FREECADCMD, os.path.join(MACROS, "app_session.py")] + args, home, out, {})
    with open(out / "app.json") as f:
        r = json.load(f)
    assert "error" not in r, r["error"]
    expected_root = REPO if how == "namespace" else str(home)
    assert os.path.realpath(r["package_file"]).startswith(os.path.realpath(expected_root)), r["package_file"]
    assert r["gui_up"] is False and r["gui_modules"] == []
    assert r["created"]["status"] == "OK" and r["created"]["faces"] == r["created"]["shape_faces"] > 0
    again = r["reopened"]
    assert again["proxy"] == "QuadPatchFeature" and again["degree"] == 1 and again["valid"]
    assert again["status"] == "OK" and again["faces"] == again["patches"]


def test_package_xml_is_what_the_addon_manager_and_freecad_read():
    from freecad.quadpatch import fcenv
    try:
        FreeCAD = fcenv.load_freecad()
    except fcenv.FreeCADNotFound:
        pytest.skip("FreeCAD is not installed")
    import freecad.quadpatch
    meta = FreeCAD.Metadata(os.path.join(REPO, "package.xml"))
    assert meta.Name == "QuadPatch" and meta.Version == freecad.quadpatch.__version__
    assert meta.supportsCurrentFreeCAD()
    assert os.path.isfile(os.path.join(REPO, meta.Icon))
    (wb,) = meta.Content["workbench"]
    assert wb.Classname == "QuadPatchWorkbench"
    # FreeCAD runs <repo>/<subdirectory>/InitGui.py: it must be the root one.
    assert os.path.isfile(os.path.join(REPO, wb.Subdirectory, "InitGui.py"))
    assert not os.path.exists(os.path.join(REPO, "freecad", "__init__.py")), "would shadow FreeCAD's own package"
