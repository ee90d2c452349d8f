#!/usr/bin/python3
"""Digest of every output QuadPatch writes for a set of meshes: the safety net of a refactor.

    /usr/bin/python3 tools/output_digest.py [--meshes DIR] [--out FILE] [--check FILE] [--no-step]

For each mesh (every mesh file in DIR, default ../shared/meshes, plus
tests/data/fandisk.obj and a generated torus) it runs the real command line:
``decompose --json`` with both methods and ``convert -o X.step`` with the
default parameters, and records the SHA-256 of the JSON report and of the
STEP file.  The STEP header's FILE_NAME entity (time stamp, temporary file
name) is left out of the digest; everything else must be byte-identical.

``--out FILE`` writes the digests as JSON; ``--check FILE`` compares with a
file written earlier and exits 1 naming every output that differs.  A
refactor that claims "same outputs" runs ``--out`` before and ``--check``
after.
"""
import argparse
import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(REPO, "tests"))

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off")
_FILE_NAME = re.compile(rb"FILE_NAME\(.*?\);", re.S)


def step_digest(path):
    """SHA-256 of a STEP file without its FILE_NAME header entity (time and name of the run)."""
    with open(path, "rb") as f:
        data = f.read()
    return hashlib.sha256(_FILE_NAME.sub(b"FILE_NAME();", data, count=1)).hexdigest()


def meshes(folder, scratch):
    """(name, path) of every mesh to digest: the folder's, fandisk from tests/data and a torus."""
    found = []
    if os.path.isdir(folder):
        found = [(os.path.splitext(f)[0], os.path.join(folder, f)) for f in sorted(os.listdir(folder))
                 if f.lower().endswith(MESH_SUFFIXES)]
    found.append(("tests-fandisk", os.path.join(REPO, "tests", "data", "fandisk.obj")))
    from meshgen import torus, write_obj
    torus_path = os.path.join(scratch, "torus.obj")
    write_obj(torus_path, *torus(24, 36))
    found.append(("torus-24x36", torus_path))
    return found


def run_cli(*args):
    cmd = ["/usr/bin/python3", "-m", "freecad.quadpatch", *args]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if res.returncode != 0:
        return f"exit {res.returncode}: {res.stderr.strip().splitlines()[-1:]}"
    return None


def digest_mesh(path, scratch, with_step):
    """{output name: digest or error text} for one mesh."""
    out = {}
    for method in ("paper", "improved"):
        js = os.path.join(scratch, f"d-{method}.json")
        err = run_cli("decompose", path, "--json", js, "--method", method)
        out[f"decompose-{method}.json"] = err or _report_digest(js)
    if with_step:
        step, js = os.path.join(scratch, "c.step"), os.path.join(scratch, "c.json")
        err = run_cli("convert", path, "-o", step, "--json", js)
        out["convert.step"] = err or step_digest(step)
        out["convert.json"] = err or _report_digest(js)
    return out


def _report_digest(path):
    """A JSON report's digest without the paths of this run's own files (they live in a temporary folder)."""
    with open(path) as f:
        report = json.load(f)
    for key in ("source", "mesh", "step", "iges", "png"):
        report.pop(key, None)
    return hashlib.sha256(json.dumps(report, sort_keys=True).encode()).hexdigest()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--meshes", default=os.path.join(REPO, "..", "shared", "meshes"))
    ap.add_argument("--out", help="write the digests here (JSON)")
    ap.add_argument("--check", help="compare with digests written earlier; exit 1 on any difference")
    ap.add_argument("--no-step", action="store_true", help="decompositions only (fast)")
    ap.add_argument("--only", default=None, help="comma-separated parts of mesh names")
    args = ap.parse_args(argv)
    result = {}
    with tempfile.TemporaryDirectory() as scratch:
        for name, path in meshes(args.meshes, scratch):
            if args.only and not any(k in name for k in args.only.split(",")):
                continue
            result[name] = digest_mesh(path, scratch, not args.no_step)
            print(f"{name}: " + ", ".join(f"{k} {v[:12]}" for k, v in result[name].items()), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1, sort_keys=True)
    if args.check:
        with open(args.check) as f:
            before = json.load(f)
        diffs = [f"{m}/{k}" for m in result for k in result[m]
                 if m in before and k in before[m] and before[m][k] != result[m][k]]
        missing = [m for m in result if m not in before]
        for d in diffs:
            print(f"DIFFERS: {d}")
        if missing:
            print(f"not in {args.check}: {', '.join(missing)}")
        print("same outputs" if not diffs else f"{len(diffs)} outputs differ")
        return 1 if diffs else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
