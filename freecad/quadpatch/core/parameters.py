"""Every QuadPatch parameter, declared once.

Why: a parameter used to be spelled out in the core's Params, the feature's
properties, the macro keywords, the command line, the task panel, the
preferences page and the README, and the copies drifted.  Each of those is now
generated from the :data:`PARAMETERS` below, so adding a parameter means
declaring it here, implementing it, and testing it.

Pure Python (no FreeCAD, no numpy): the CLI's option parser, the GUI and the
README script all read it cheaply.  Angles are radians here and in the core;
FreeCAD shows them in degrees (see :meth:`Parameter.to_property`).

``python3 -m freecad.quadpatch.core.parameters --markdown`` prints the
README's parameter table.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from fractions import Fraction
from typing import Optional, Tuple

PAPER = "the paper (Bénière et al.)"
#: The paper, in full, for the GUI's tooltips and the README.
CITATION = ("R. Bénière, G. Subsol, W. Puech, G. Gesquière, F. Le Breton: \"Decomposition of a 3D triangular mesh "
            "into quadrangulated patches\", SciTePress, 2010")
METHODS = ("paper", "improved")
DEGREES = (1, 3)          # what the CAD layer builds: bilinear or bicubic faces
KINDS = ("angle", "float", "int", "bool", "choice")
GROUPS = ("pairing", "patches", "improved method", "surfaces")
#: The GUI's title of each group (the task panel and the preferences page show the parameters grouped).
GROUP_TITLES = {"pairing": "Pairing triangles into quads", "patches": "Patches",
                "improved method": "Improved method only", "surfaces": "CAD surfaces"}
#: The GUI's unit suffix of each declared unit (angles are degrees there).
GUI_UNITS = {"rad": "\u00b0", "quads": "quads", "patches": "patches"}
#: Where the preferences page stores the defaults of new features, one key per property name.
PREFERENCES = "User parameter:BaseApp/Preferences/Mod/QuadPatch"


@dataclass(frozen=True)
class Parameter:
    """One parameter: what it is called in each layer, its kind, default and range, and its words.

    minimum/maximum bound the valid values (radians for angles); a bound with
    ``*_open`` set is excluded.  ``editor`` is (low, high, step) the GUI's
    spin boxes offer, in the document's unit (degrees for angles), when that
    is narrower than the valid range.
    """

    name: str                     # core keyword (Params field, make_patches keyword)
    kind: str                     # one of KINDS
    default: object
    label: str                    # human label
    tooltip: str                  # names the paper, says what a bigger value does
    flag: str                     # command-line option (a --no-... flag turns a default-True bool off)
    prop: str                     # FreeCAD property name: also the preferences key
    group: str                    # one of GROUPS
    method: str = "both"          # "both" or "improved"
    layer: str = "core"           # "core" (Params) or "cad" (build_shape)
    unit: str = ""                # "rad" for angles, else what the number counts
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    minimum_open: bool = False
    choices: Tuple = ()
    editor: Tuple = ()            # (low, high, step) in the document's unit
    decimals: int = 1             # of a float spin box
    metavar: str = ""             # command-line placeholder
    commands: Tuple[str, ...] = ("decompose", "convert")
    symbol: str = ""              # the GUI shows it in brackets after the label: the paper's name for it

    @property
    def gui_label(self) -> str:
        """The label with the symbol in brackets, as the task panel and the preferences page show it."""
        return f"{self.label} ({self.symbol})" if self.symbol else self.label

    @property
    def gui_unit(self) -> str:
        """The unit the GUI's editor shows after the number ('' for none)."""
        return GUI_UNITS.get(self.unit, "")

    def gui_tooltip(self) -> str:
        """The tooltip, then the valid values and the default in the GUI's units, then the paper in full."""
        unit = self.gui_unit
        def shown(value):
            text = f"{self.to_property(value):g}" if self.kind in ("angle", "float") else str(value)
            return f"{text}{unit if unit == chr(176) else (' ' + unit if unit else '')}"
        if self.choices:
            valid = "one of " + ", ".join(str(c) for c in self.choices)
        elif self.kind == "bool":
            valid = "on or off"
        else:
            low, high = self.minimum, self.maximum
            valid = (f"from {shown(low)}" + ("" if not self.minimum_open else " (excluded)") if low is not None
                     else "any") + (f" to {shown(high)}" if high is not None else "")
        only = " Used by the improved method only." if self.method == "improved" else ""
        default = ("on" if self.default else "off") if self.kind == "bool" else shown(self.default)
        return f"{self.tooltip}{only}\nValid: {valid}; default {default}.\nPaper: {CITATION}."

    @property
    def property_type(self) -> str:
        """The FreeCAD property type (Degree stays an integer so that saved documents still open)."""
        if self.kind == "choice" and isinstance(self.default, str):
            return "App::PropertyEnumeration"
        return {"angle": "App::PropertyAngle", "float": "App::PropertyFloat", "bool": "App::PropertyBool",
                "int": "App::PropertyInteger", "choice": "App::PropertyInteger"}[self.kind]

    @property
    def property_group(self) -> str:
        """The property editor's group (the names saved documents already hold)."""
        return "Decomposition" if self.layer == "core" else "Surface"

    @property
    def python_type(self):
        return {"angle": float, "float": float, "int": int, "bool": bool}.get(self.kind, type(self.default))

    @property
    def stored_as_index(self) -> bool:
        """Whether the preferences store this choice as its index (a combo box of words) or its value."""
        return self.kind == "choice" and isinstance(self.default, str)

    def in_range(self, value) -> bool:
        """Whether a plain number or choice is valid (kinds are the caller's to check first)."""
        if self.choices:
            return value in self.choices
        if self.minimum is not None and (value < self.minimum or (self.minimum_open and value == self.minimum)):
            return False
        return self.maximum is None or value <= self.maximum

    def range_words(self) -> str:
        """The valid values in words, as error messages and the README say them: '>= 0', 'between 0 and 2*pi'."""
        if self.choices:
            return "one of " + ", ".join(str(c) for c in self.choices)
        low, high = (None if b is None else self.shown(b) for b in (self.minimum, self.maximum))
        if low is not None and high is not None:
            return f"between {low} and {high}"
        if low is not None:
            return f"{'>' if self.minimum_open else '>='} {low}"
        return f"<= {high}" if high is not None else "any"

    def shown(self, value, star=True) -> str:
        """A value as the user types it: angles as multiples of pi ('5*pi/6'), numbers without noise."""
        if self.kind == "angle" and value:
            f = Fraction(value / math.pi).limit_denominator(12)
            if abs(float(f) * math.pi - value) < 1e-12:
                k = "" if f.numerator == 1 else f"{f.numerator}{'*' if star else ''}"
                return f"{k}pi" + ("" if f.denominator == 1 else f"/{f.denominator}")
        if isinstance(value, bool):
            return str(value)
        return f"{value:g}" if isinstance(value, float) else str(value)

    def to_property(self, value):
        """A core value as the document holds it: degrees for an angle (rounded so 2*pi/3 shows as 120)."""
        return round(math.degrees(value), 9) if self.kind == "angle" else value

    def from_property(self, value):
        """A document value as the core takes it (radians for an angle), converted to the declared type."""
        return math.radians(value) if self.kind == "angle" else self.python_type(value)

    def editor_range(self) -> Tuple:
        """(low, high, step) for a spin box, in the document's unit."""
        if self.editor:
            return self.editor
        low, high = (self.to_property(b) for b in (self.minimum, self.maximum))
        return (low, high, 1)

    @property
    def inverted_flag(self) -> bool:
        return self.flag.startswith("--no-")


def _p(**kw) -> Parameter:
    return Parameter(**kw)


PARAMETERS: Tuple[Parameter, ...] = (
    _p(name="q_max", kind="angle", default=math.pi / 2, unit="rad", minimum=0.0, editor=(0.0, 360.0, 5.0),
       label="Largest quad quality Q", flag="--q-max", prop="Qmax", group="pairing", metavar="RAD", symbol="Qmax",
       tooltip=f"Quads whose quality Q (Eq. 1 of {PAPER}) exceeds this are never formed; the paper uses "
               "90 degrees. A bigger value forms more, less regular quads."),
    _p(name="phi_min", kind="angle", default=5 * math.pi / 6, unit="rad", minimum=0.0, maximum=2 * math.pi,
       editor=(0.0, 180.0, 5.0), label="Smallest dihedral angle", flag="--phi-min", prop="PhiMin",
       group="pairing", metavar="RAD", symbol="\u03c6min",
       tooltip=f"Two triangles folded sharper than this never form a quad ({PAPER} uses 150 degrees). "
               "A bigger value keeps more folds as patch borders: smaller, flatter patches."),
    _p(name="min_polygon_quads", kind="int", default=2, unit="quads", minimum=1, maximum=None,
       editor=(1, 100000, 1), label="Smallest quad region", flag="--min-polygon-quads", prop="MinPolygonQuads",
       group="patches", metavar="N",
       tooltip=f"Rectilinear quad regions with fewer quads are dropped and their triangles left over "
               f"({PAPER} drops single-quad ones). A bigger value leaves more triangles over."),
    _p(name="min_patch_quads", kind="int", default=1, unit="quads", minimum=1, editor=(1, 100000, 1),
       label="Smallest patch", flag="--min-patch-quads", prop="MinPatchQuads", group="patches", metavar="N",
       tooltip="Patches with fewer quads are dissolved into leftover triangles; 1 keeps every patch, as "
               f"{PAPER} does. A bigger value gives fewer, larger patches and more leftover triangles."),
    _p(name="leftover_price", kind="float", default=0.4, unit="patches", minimum=0.0, minimum_open=True,
       editor=(0.01, 10.0, 0.1), decimals=2, label="Price of a leftover triangle", flag="--leftover-price",
       prop="LeftoverPrice", group="improved method", method="improved", metavar="P",
       tooltip="Improved method (not in " + PAPER + "): what one leftover triangle costs, in patches, when "
               "small patches are re-packed. 0.4 gives the fewest patches, 1 the fewest CAD faces; a bigger "
               "value covers more triangles with small patches."),
    _p(name="phi_floor", kind="angle", default=2 * math.pi / 3, unit="rad", minimum=0.0, maximum=2 * math.pi,
       editor=(0.0, 180.0, 5.0), label="Dihedral angle for isolated folds", flag="--phi-floor", prop="PhiFloor",
       group="improved method", method="improved", metavar="RAD", symbol="\u03c6floor",
       tooltip="Improved method: isolated folds (noise, not part of a crease) may be merged down to this "
               f"dihedral angle instead of the smallest dihedral angle ({PAPER} suggests relaxing it where the "
               "surface is rough); that angle or more turns it off. A bigger value merges fewer folds."),
    _p(name="periodic", kind="bool", default=True, label="Allow closed (periodic) patches", flag="--no-periodic",
       prop="Periodic", group="patches",
       tooltip="Allow patches that close on themselves, such as tubes and tori (an extension of "
               f"{PAPER}). Off, every patch is an open grid."),
    _p(name="method", kind="choice", default="improved", choices=METHODS, label="Method", flag="--method",
       prop="Method", group="pairing",
       tooltip=f"'paper' reproduces {PAPER}; 'improved' is QuadPatch's own refinement, with fewer patches."),
    _p(name="degree", kind="choice", default=3, choices=DEGREES, label="B-spline degree", flag="--degree",
       prop="Degree", group="surfaces", layer="cad", commands=("convert",),
       tooltip="Degree of each patch's B-spline surface: 1 (bilinear, the patch's quads as they are) or 3 "
               f"(bicubic, smooth as the surfaces of {PAPER})."),
    _p(name="tangent_seams", kind="bool", default=True, label="Tangent seams",
       flag="--no-tangent-seams", prop="TangentSeams", group="surfaces", layer="cad", commands=("convert",),
       tooltip="Fit each patch's derivatives across its sides to the normals it shares with its neighbours, so "
               "that faces meet tangentially where the mesh is smooth, and curve the leftover triangles (not "
               f"in {PAPER}). Off is several times faster, with seams tangent only at the vertices."),
    _p(name="analytic", kind="bool", default=False, label="Exact analytic faces (experimental)",
       flag="--analytic", prop="Analytic", group="surfaces", layer="cad", commands=("convert",),
       tooltip="A mesh exported from CAD whose every triangle lies on a plane, cylinder, cone, sphere or torus "
               "(to the file's coordinate precision) becomes one exact face per such region, as the part's "
               f"own faces were (not in {PAPER}); any other mesh is built from patches as usual."),
    _p(name="keep_triangles", kind="bool", default=True, label="Keep leftover triangles as faces",
       flag="--no-triangles", prop="KeepTriangles", group="surfaces", layer="cad", commands=("convert",),
       tooltip="Keep the leftover triangles as faces so that the shape stays closed, as "
               f"{PAPER} does (flat ones as planes, curved ones as bicubic faces joined smoothly to their "
               "neighbours); off, only the patches' surfaces are built."),
)

BY_NAME = {p.name: p for p in PARAMETERS}
BY_PROPERTY = {p.prop: p for p in PARAMETERS}
CORE = tuple(p for p in PARAMETERS if p.layer == "core")     # the Params fields, in their order
CAD = tuple(p for p in PARAMETERS if p.layer == "cad")       # build_shape's keywords


def cli_help(p: Parameter) -> str:
    """The option's --help text: label, unit, default, and the method it applies to."""
    words = p.label[0].lower() + p.label[1:]
    if p.inverted_flag:
        text = f"turn off: {words} (on by default)"
    elif p.kind == "bool":
        text = f"turn on: {words} (off by default)"
    else:
        unit = {"rad": "radians; "}.get(p.unit, "")
        text = f"{words} ({unit}default {p.shown(p.default, star=False)})"
    return ("improved method: " + text) if p.method == "improved" else text


def markdown_table() -> str:
    """The README's parameter table (between its ``<!-- parameters -->`` markers)."""
    rows = ["| Parameter | Option | Property | Default | Valid values | What it does |",
            "|---|---|---|---|---|---|"]
    for p in PARAMETERS:
        unit = "" if p.unit in ("", "rad") else f" {p.unit}"
        default = p.shown(p.default) + unit
        if p.kind == "angle":
            default += f" ({p.to_property(p.default):g}°)"
        valid = "True, False" if p.kind == "bool" else p.range_words() + ("" if p.kind != "angle" else " (radians)")
        rows.append(f"| `{p.name}` | `{p.flag}` | `{p.prop}` | {default} | {valid} | "
                    f"**{p.label}**. {p.tooltip.replace(PAPER, 'the paper')} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    if sys.argv[1:] != ["--markdown"]:
        sys.exit("usage: python3 -m freecad.quadpatch.core.parameters --markdown")
    sys.stdout.write(markdown_table())
