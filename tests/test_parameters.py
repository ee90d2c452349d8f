"""The parameter declaration (core/parameters.py) is the one source of every layer's parameters.

Each declared parameter must appear, with the declared default, range or
choices, as a Params field, a feature property, a make_patches keyword, a
command-line option and in the README's table; the task panel and the
preferences page are checked against it in the real GUI (tests/test_gui.py).
"""
import ast
import dataclasses
import os
import re

import pytest

from freecad.quadpatch import cli
from freecad.quadpatch.core.model import MeshError, Params
from freecad.quadpatch.core.parameters import CAD, CORE, PARAMETERS, markdown_table

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_every_core_parameter_is_a_params_field_with_its_default_in_order():
    fields = dataclasses.fields(Params)
    assert [f.name for f in fields] == [p.name for p in CORE]
    assert [f.default for f in fields] == [p.default for p in CORE]
    # the CAD parameters are keywords of build_shape and run_convert, with the same defaults
    import inspect
    from freecad.quadpatch.cad.build import build_shape
    from freecad.quadpatch.cad.convert import run_convert
    for fn in (build_shape, run_convert):
        keywords = inspect.signature(fn).parameters
        assert all(keywords[p.name].default == p.default for p in CAD), fn.__name__
    assert {"degree", "keep_triangles", "tangent_seams"} <= {p.name for p in CAD}


@pytest.mark.parametrize("p", [p for p in CORE if p.kind in ("angle", "float", "int")], ids=lambda p: p.name)
def test_validation_refuses_values_outside_the_declared_range(p):
    assert p.in_range(p.default)
    Params(**{p.name: p.default}).validated()
    below = p.minimum if p.minimum_open else p.minimum - (1 if p.kind == "int" else 1e-9)
    with pytest.raises(MeshError, match=p.name):
        Params(**{p.name: below}).validated()
    if p.maximum is not None:
        with pytest.raises(MeshError, match=p.name):
            Params(**{p.name: p.maximum + 1e-9}).validated()


def test_validation_refuses_undeclared_choices():
    for p in CORE:
        if p.kind == "choice":
            with pytest.raises(MeshError, match=p.name):
                Params(**{p.name: "not-a-choice"}).validated()


def _options(command):
    sub = cli.parser()._subparsers._group_actions[0].choices[command]
    return {a.option_strings[0]: a for a in sub._actions if a.option_strings}


@pytest.mark.parametrize("p", PARAMETERS, ids=lambda p: p.name)
def test_every_parameter_is_a_command_line_option_with_its_default(p):
    for command in ("decompose", "convert"):
        options = _options(command)
        if command not in p.commands:
            assert p.flag not in options
            continue
        action = options[p.flag]
        assert action.dest == p.name and action.help
        if p.inverted_flag:
            assert action.default is True and action.const is False
        else:
            assert action.default == p.default
            assert tuple(action.choices or ()) == tuple(p.choices)


def test_the_command_line_gives_the_declared_defaults():
    args = cli.parser().parse_args(["convert", "m.obj", "-o", "m.step"])
    assert cli._params(args) == Params()
    assert (args.degree, args.keep_triangles) == (3, True)
    args = cli.parser().parse_args(["convert", "m.obj", "-o", "m.step", "--no-periodic", "--no-triangles",
                                    "--degree", "1", "--q-max", "pi/3"])
    assert cli._params(args).periodic is False and args.keep_triangles is False and args.degree == 1


def test_the_feature_and_its_keywords_follow_the_declaration():
    pytest.importorskip("freecad.quadpatch.fcenv")
    from freecad.quadpatch import fcenv
    try:
        fcenv.load_freecad()
    except fcenv.FreeCADNotFound:
        pytest.skip("FreeCAD is not installed")
    from freecad.quadpatch import feature
    assert [q[0] for q in feature.PARAMETERS] == [p.prop for p in PARAMETERS]
    for (prop, ptype, group, tip, default), p in zip(feature.PARAMETERS, PARAMETERS):
        assert (ptype, tip, default) == (p.property_type, p.tooltip, p.to_property(p.default))
        assert group == ("Decomposition" if p.layer == "core" else "Surface")
        assert feature._KEYWORDS[p.name] == p.prop
    assert feature.preference_defaults() == {q[0]: q[4] for q in feature.PARAMETERS}


def test_every_tooltip_names_the_paper_and_every_label_is_words():
    for p in PARAMETERS:
        assert "Bénière et al." in p.tooltip, p.name
        assert p.label[0].isupper() and p.flag.startswith("--"), p.name


def test_the_feature_imports_nothing_from_the_gui():
    for name in ("feature.py", "hooks.py", "colours.py", os.path.join("core", "parameters.py")):
        tree = ast.parse(open(os.path.join(ROOT, "freecad", "quadpatch", name), encoding="utf-8").read())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                assert "gui" not in (node.module or "") and "FreeCADGui" != node.module, (name, node.module)
            if isinstance(node, ast.Import):
                assert all("FreeCADGui" not in a.name and ".gui" not in a.name for a in node.names), name


def test_the_readme_table_is_the_declaration_s():
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    m = re.search(r"<!-- parameters:[^\n]*-->\n(.*?)<!-- /parameters -->", text, re.S)
    assert m, "README.md lacks the parameters markers"
    assert m.group(1) == markdown_table(), "run: python3 -m freecad.quadpatch.core.parameters --markdown"
