"""The workbench in a real FreeCAD: GUI under xvfb-run, and freecadcmd, installed the ways users install it.

Each run starts FreeCAD with a throw-away HOME (so the user's own FreeCAD
settings and Mod/ folder are neither used nor touched), drives it with a macro
from tests/gui_macros/ and judges the JSON the macro writes.  A run fails if
FreeCAD exits non-zero or prints a Python traceback.
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import zlib

import numpy as np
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
    assert reg["commands"] == ["QuadPatch_Decompose", "QuadPatch_Export", "QuadPatch_ImportExact"] and reg["toolbar"]

    d = r["decompose"]
    assert d["command_inactive_without_mesh"] and d["command_active_with_mesh"]
    # The folded mesh (standin.folded_mesh) gives several patches and a few leftover triangles.
    assert d["features"] == 1 and d["status"] == "OK" and d["patches"] >= 2 and d["leftover"] >= 1
    assert d["new_undo"] == ["Decompose mesh into patches"], "the command must be one transaction"
    assert d["source_hidden"] and d["mesh_unchanged"] and d["children"] == ["Grid"]
    assert d["icon_exists"] and d["icon"].endswith("QuadPatchFeature.svg")
    # One colour per face: its patch's blue, or green for a leftover triangle.
    assert d["faces"] == len(d["face_patch"]) == len(d["colours"]) > 0
    assert np.allclose(d["colours"], d["expected_colours"], atol=1e-6)
    for k, c in zip(d["face_patch"], d["colours"]):
        if k < 0:
            assert c[1] > c[0] and c[1] > c[2], c          # green
        else:
            assert c[2] > c[0] and c[2] > c[1] - 0.05, c   # blue
    # The one colour scheme (freecad.quadpatch.colours): the PNG's colours in the 3D view.
    from freecad.quadpatch import colours
    assert np.allclose([c[:3] for c in d["colours"]], colours.face_rgb(d["face_patch"]), atol=1e-6)
    assert colours.LEFTOVER_GREEN == (0.30, 0.72, 0.30)
    patch_colours = {tuple(c) for k, c in zip(d["face_patch"], d["colours"]) if k >= 0}
    assert len(patch_colours) == len({k for k in d["face_patch"] if k >= 0}), "each patch its own shade"

    img = read_png(r["image"]["path"])
    rgb = img[:, :, :3].astype(int)
    background = (rgb > 245).all(axis=2)
    assert background.mean() < 0.95, "the 3D view image is blank"
    bluish = (rgb[:, :, 2] > rgb[:, :, 0] + 20)
    assert bluish.sum() > 500, "no patch colour visible in the 3D view"
    greenish = (rgb[:, :, 1] > rgb[:, :, 0] + 20) & (rgb[:, :, 1] > rgb[:, :, 2] + 20)
    assert greenish.sum() > 20, "leftover triangles not green in the 3D view"

    u = r["undo"]
    assert u["changed"]["faces"] == d["patches"] == len(u["changed"]["colours"])
    assert u["undone"]["faces"] == d["faces"] and np.allclose(u["undone"]["colours"], d["colours"])
    assert u["undone_keep"] is True
    assert u["after_undo_all"] == ["Grid"], "undoing the command removes the feature"
    assert u["mesh_visible_after_undo"] and u["mesh_hidden_after_redo"]
    assert u["redone"] and u["redone_faces"] == d["faces"]

    t = r["task_panel"]
    assert t["opened"]
    assert sorted(t["shown"]) == sorted(["Qmax", "PhiMin", "Method", "LeftoverPrice", "PhiFloor", "MinPolygonQuads",
                                         "MinPatchQuads", "Periodic", "Degree", "KeepTriangles"])
    assert all(w["tooltip"] for w in t["shown"].values())
    assert_editors_follow_the_declaration(t["shown"])
    assert t["shown"]["LeftoverPrice"]["value"] == 0.4 and t["shown"]["LeftoverPrice"]["minimum"] > 0
    assert t["shown"]["PhiFloor"]["value"] == 120.0
    assert t["applied"]["faces"] == d["patches"] and t["applied"]["qmax"] == 60.0
    assert f"{d['patches']} patches" in t["applied"]["text"], "Apply shows the new numbers"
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

    if FREECADCMD:
        a = r["app_document"]
        assert a["view_proxy"] == "ViewProviderQuadPatch" and a["status"] == "OK"
        assert a["faces"] == len(a["colours"]) == len(a["face_patch"]) > 1, "coloured per face"

    e = r["export"]
    assert e["active"] and e["ok"] and e["size"] > 1000

    b = r["bad_mesh"]
    assert [x["step"] for x in r["dialogs"]] == ["export", "bad_mesh"], "only the bad mesh gives dialogs"
    assert len(b["dialogs"]) == 1 and "no triangles" in b["dialogs"][0]["text"]
    assert b["objects_unchanged"] and b["empty_visible"]
    assert "no triangles" in r["report_view"]
    m = r["mixed"]
    assert m["sources"] == ["Grid2"] and m["undo"] == ["Decompose mesh into patches"]
    assert len(m["dialogs"]) == 1 and "Empty: the mesh has no triangles" in m["dialogs"][0]["text"]

    g = r["background"]
    assert g["value"] == 42 and g["raised"] == "bad on purpose"
    assert g["ticks_while_working"] >= 1, "the GUI processed no events while the worker ran"
    assert g["cancel_outcome"] == "aborted" and g["cancel_steps"] < 20, "Esc stops the worker"

    p = r["preferences"]
    assert "error" not in p, p["error"]
    assert "QuadPatch" in p["groups"]
    assert p["widgets"] == sorted(["Qmax", "PhiMin", "Method", "LeftoverPrice", "PhiFloor", "MinPolygonQuads",
                                   "MinPatchQuads", "Periodic", "Degree", "KeepTriangles"])
    assert p["saved_qmax"] == 70.0 and p["new_feature_qmax"] == 70.0
    assert_editors_follow_the_declaration(p["editors"])
    assert p["editors"]["Degree"]["choices"] == ["1", "3"], "Degree is a 1/3 choice, not a number field"


@needs_gui
@pytest.mark.parametrize("how", ["namespace", "namespace+copied"])
def test_gui_registers_once_as_a_namespace_package(tmp_path, how):
    r = run_gui(tmp_path, how, "registration")
    reg = r["registration"]
    assert reg["workbenches"] == ["QuadPatchWorkbench"] and reg["active"] == "QuadPatchWorkbench"
    assert reg["register_again"] is False and reg["modules"] == ["freecad.quadpatch.init_gui"]
    if how == "namespace":
        assert os.path.realpath(reg["init_gui_file"]).startswith(REPO)
    assert reg["commands"] == ["QuadPatch_Decompose", "QuadPatch_Export", "QuadPatch_ImportExact"] and reg["toolbar"]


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
