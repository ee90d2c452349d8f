"""The README's parameter table is the one the declaration (core/parameters.py) renders.

Why: the table is generated, never edited by hand; a parameter added to the
declaration without regenerating the README fails here.  Each declared
parameter must also be a field of Params with the same default, and each
flag one the command line accepts.
"""
import os

from freecad.quadpatch import cli
from freecad.quadpatch.core import Params
from freecad.quadpatch.core import parameters

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN = "<!-- parameters: generated from freecad/quadpatch/core/parameters.py, do not edit by hand -->\n"
END = "<!-- /parameters -->"


def test_the_readme_table_is_the_declaration_s():
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        text = f.read()
    section = text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n") + "\n"
    assert section == parameters.markdown_table()


def test_every_declared_core_parameter_is_a_params_field_with_its_default_and_a_cli_flag():
    defaults = Params().to_dict()
    flags = {a for action in cli.parser()._subparsers._group_actions[0].choices["convert"]._actions
             for a in action.option_strings}
    for p in parameters.CORE:
        assert defaults[p.name] == p.default, p.name
        assert p.flag in flags or p.kind == "bool", p.flag
