"""Sphinx configuration: the user guide is Markdown (MyST, ``docs/guide/*.md``); the API
reference is generated from the docstrings (autodoc, autosummary over whole packages, so new
modules appear by themselves; napoleon for the Google-style "Args:" sections; MathJax for
``.. math::`` and MyST's ``$...$``)."""

import importlib.util
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import quadform_env  # noqa: E402

project = "quadform_env"
author = "quadform_env developers"
release = version = quadform_env.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx-mathjax-offline",  # MathJax copied into the build: the maths render without a network
    "myst_parser",  # the guide's Markdown pages
]
templates_path = ["_templates"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
# results/: the JSON the tables are generated from; generated_names.md: the list of generated
# blocks, a note for whoever edits the docs, not a page
exclude_patterns = ["_build", "results", "figures", "generated_names.md"]

# MyST: ::: fences for admonitions, definition lists for options, $...$ / $$...$$ maths, and
# anchors for headings down to ### so that README-style links (page.md#some-heading) resolve.
myst_enable_extensions = ["colon_fence", "deflist", "dollarmath", "amsmath"]
myst_heading_anchors = 3

autosummary_generate = True
# The [rllib] and [benchmarl] extras live in their own environments (conflicting pins): their
# modules are documented against stand-ins of those libraries.
autodoc_mock_imports = ["ray", "benchmarl"]
autodoc_default_options = {"members": True, "show-inheritance": True, "member-order": "bysource"}
autodoc_typehints = "description"
autodoc_class_signature = "separated"
autodoc_preserve_defaults = True
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" as fields: dataclass fields are not described twice
napoleon_use_rtype = False

html_theme = "furo"
html_title = f"quadform_env {release}"


# Unicode maths in the docstrings writes absolute values and norms as |x| (``|cos φ|``,
# ``|ψ_i − ψ_L|``); reST would read them as substitution references. Escape such pairs of bars
# outside literals, :math: roles and ``.. math::`` blocks, so that they render as written.
_ABSOLUTE = re.compile(r"(?<![\\|\w])\|(?=[^\s|])([^|`]*?[^\s|\\])\|(?![|\w])")
_LITERAL = re.compile(r"(``.*?``|:math:`[^`]*`)")


def _escape_bars(line: str) -> str:
    if re.match(r"\s*(\| |\|$|\+[-=])", line):  # line blocks and grid tables
        return line
    parts = _LITERAL.split(line)
    return "".join(part if k % 2 else _ABSOLUTE.sub(r"\\|\1\\|", part) for k, part in enumerate(parts))


def _absolute_values(app, what, name, obj, options, lines) -> None:
    math_indent = None
    for k, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if math_indent is not None and (not line.strip() or indent > math_indent):
            continue  # inside a ``.. math::`` block
        math_indent = indent if line.lstrip().startswith(".. math::") else None
        if math_indent is None:
            lines[k] = _escape_bars(line)


def _load_generator():
    spec = importlib.util.spec_from_file_location("quadform_docs_generate", ROOT / "docs" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def _check_generated(app, config) -> None:
    """Fail the build when a generated table differs from its JSON (``docs/generate.py``).

    The build checks and does not regenerate: the tables live in the committed Markdown (the
    README is read on the repository's front page, not through this site), so rewriting them
    here would let a stale committed table pass; a stale one must be regenerated and
    committed."""
    from sphinx.errors import ConfigError

    generator = _load_generator()
    try:
        stale = generator.stale_blocks()
    except generator.GenerateError as error:
        raise ConfigError(f"generated blocks: {error}") from None
    if stale:
        lines = "\n".join(generator.describe(block) for block in stale)
        raise ConfigError(f"stale generated blocks (run python docs/generate.py):\n{lines}")


def setup(app) -> None:
    app.connect("autodoc-process-docstring", _absolute_values)
    app.connect("config-inited", _check_generated)
