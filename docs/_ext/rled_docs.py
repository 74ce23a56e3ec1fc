"""Sphinx extension of rled-control's documentation site: the pages made from other files.

At ``builder-inited`` (before Sphinx reads any page) it writes ``docs/_generated/``, which is
not in git and is rewritten on every build:

- ``api/``: one page per module of :mod:`rled_control`, found by walking the package (a module
  added or split later gets its page without an edit to the docs). A page shows the module's
  docstring, its submodules (for a package), the public names the module defines (autodoc:
  every name of ``__all__``, or every name not starting with ``_`` when there is no
  ``__all__``) and, linked, the public names it re-exports from elsewhere (so each object is
  described once, at its home, and no cross-reference has two targets);
- ``design/``: ``docs/DESIGN.md`` split at its ``##`` headings, one page per section (the
  text stays in DESIGN.md, which other work edits; a section added there gets its page);
- ``notebooks/``: a copy of every ``notebooks/*.ipynb`` (rendered with their stored outputs,
  never executed here: the test suite executes them), and ``tutorials.md``, the page that
  lists them together with ``docs/your_controller.md`` when that file exists.

It also resolves a cross-reference to a re-exported name (``rled_control.SPIDController``)
to the object's home (``rled_control.controllers.spid.law.SPIDController``).
"""

from __future__ import annotations

import ast
import builtins
import functools
import importlib
import inspect
import pkgutil
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from docutils import nodes
from sphinx.addnodes import pending_xref
from sphinx.application import Sphinx
from sphinx.environment import BuildEnvironment
from sphinx.errors import PycodeError
from sphinx.pycode import ModuleAnalyzer
from sphinx.util.inspect import object_description

PACKAGE = "rled_control"
#: Guide pages that other work adds; each joins the tutorials page when its file exists.
OPTIONAL_PAGES = ("your_controller", "engines")


# ------------------------------------------------------------------------------ API pages
def public_modules(package: str = PACKAGE) -> list[str]:
    """Every importable module of ``package`` whose dotted path has no part starting with ``_``.

    Found by walking the package's folders (``pkgutil.walk_packages``), so it lists the files
    that exist, not the aliases of :mod:`rled_control._moved`.
    """
    root = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(root.__path__, prefix=f"{package}."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        names.append(info.name)
    return sorted(names)


@dataclass(frozen=True)
class ModuleNames:
    """The public names of one module, split by where they are defined.

    Attributes:
        defined: names the module's own source defines (assignment, ``def``, ``class``).
        reexported: name -> the dotted path of the object's home, for names imported from
            another module of the package.
        external: names imported from outside the package (listed, not described).
    """

    defined: tuple[str, ...]
    reexported: dict[str, str]
    external: tuple[str, ...]


def _source_definitions(module: ModuleType) -> tuple[list[str], dict[str, str]]:
    """Top-level names ``module``'s source defines, and name -> dotted source of its imports."""
    return _source_definitions_of(module.__name__)


@functools.cache
def _source_definitions_of(module_name: str) -> tuple[list[str], dict[str, str]]:
    """:func:`_source_definitions` of the module named ``module_name`` (parsed once).

    Imports are read anywhere in the file (an ``if TYPE_CHECKING:`` block of a package that
    re-exports lazily through ``__getattr__`` among them).
    """
    module = importlib.import_module(module_name)
    path = getattr(module, "__file__", None)
    if not path or not path.endswith(".py"):
        return [], {}
    tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    defined: list[str] = []
    imported: dict[str, str] = {}
    package = module.__name__ if path.endswith("__init__.py") else module.__package__ or ""
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            defined.append(node.name)
        elif isinstance(node, ast.Assign):
            defined += [target.id for target in node.targets if isinstance(target, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            defined.append(node.target.id)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            source = node.module or ""
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                source = ".".join([*base, source] if source else base)
            for alias in node.names:
                imported[alias.asname or alias.name] = f"{source}.{alias.name}"
    return defined, imported


def _home(obj: Any, fallback: str) -> str:
    """The dotted path where ``obj`` is defined (its module and qualified name)."""
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if isinstance(module, str) and isinstance(qualname, str) and "<" not in qualname:
        return f"{module}.{qualname}"
    return fallback


def _has_home(obj: Any) -> bool:
    """Whether ``obj`` is a class or a routine (it knows the module that defines it)."""
    return isinstance(obj, type) or inspect.isroutine(obj)


def module_names(module: ModuleType) -> ModuleNames:
    """The public names of ``module``: ``__all__``, else every name without a leading ``_``.

    Without ``__all__`` only the names the module defines itself count (its imports are not
    its API). A class or function belongs where its ``__module__`` says; any other value
    where the source assigns it.
    """
    defined_here, imported = _source_definitions(module)
    declared = getattr(module, "__all__", None)
    if declared is None:
        declared = [name for name in dict.fromkeys(defined_here) if not name.startswith("_")]
    defined: list[str] = []
    reexported: dict[str, str] = {}
    external: list[str] = []
    for name in declared:
        obj = getattr(module, name, None)
        if _has_home(obj):
            home = _home(obj, f"{module.__name__}.{name}")
            here = getattr(obj, "__module__", None) == module.__name__
        else:
            here = name in defined_here or name not in imported
            home = f"{module.__name__}.{name}" if here else imported[name]
        if here:
            defined.append(name)
        elif home.startswith(f"{PACKAGE}."):
            reexported[name] = home
        else:
            external.append(name)
    return ModuleNames(tuple(defined), reexported, tuple(external))


def _is_package(module: ModuleType) -> bool:
    return hasattr(module, "__path__")


def _role(obj: Any) -> str:
    if isinstance(obj, type):
        return "class"
    if inspect.isroutine(obj):
        return "func"
    return "data"


def module_page(name: str, modules: list[str]) -> str:
    """The reStructuredText of the API page of module ``name``."""
    module = importlib.import_module(name)
    names = module_names(module)
    title = f"``{name}``"
    lines = [title, "=" * len(title), "", f".. automodule:: {name}", "   :no-members:", ""]
    children = [other for other in modules if other.rpartition(".")[0] == name]
    if children:
        lines += ["Submodules", "----------", "", ".. toctree::", "   :maxdepth: 1", ""]
        lines += [f"   {child}" for child in children]
        lines.append("")
    if names.reexported or names.external:
        lines += ["Re-exported here", "----------------", ""]
        for short, home in names.reexported.items():
            role = _role(getattr(module, short, None))
            lines.append(f"- :py:{role}:`{short} <{home}>` (defined in :mod:`{home_module(home)}`)")
        for short in names.external:
            lines.append(f"- ``{short}`` (from outside the package)")
        lines.append("")
    if names.defined:
        lines += ["Defined here", "------------", ""]
        comments = _doc_comments(name)
        for short in names.defined:
            obj = getattr(module, short, None)
            role = _role(obj)
            if role == "data":
                lines += _data_entry(short, obj, comments.get(short))
            else:
                lines += [
                    f".. auto{'class' if role == 'class' else 'function'}:: {name}.{short}",
                    "",
                ]
    return "\n".join(lines)


def _doc_comments(name: str) -> dict[str, list[str]]:
    """Module-level name -> its ``#:`` doc comment (or string after it), from the source."""
    try:
        docs = ModuleAnalyzer.for_module(name).find_attr_docs()
    except PycodeError:
        return {}
    return {attribute: lines for (scope, attribute), lines in docs.items() if scope == ""}


def _data_entry(name: str, value: Any, comment: list[str] | None) -> list[str]:
    """A ``py:data`` description of a module constant: its value and its doc comment.

    Not ``autodata``: for a value without a doc comment autodoc shows the docstring of the
    value's type (``numpy.ndarray``'s for an alias ``Array = NDArray[np.float64]``).
    """
    text = object_description(value)
    if len(text) > 200 or "\n" in text:
        text = f"{type(value).__module__}.{type(value).__qualname__}(...)"
    # the name as written inside the module's context (the automodule above set it)
    lines = [f".. py:data:: {name}", f"   :value: {text}", ""]
    body = list(comment or [])
    escape_absolute_values(None, "data", name, value, None, body)  # as autodoc would
    lines += [f"   {line}" if line else "" for line in body]
    return [*lines, ""]


def home_module(home: str) -> str:
    """The module part of a dotted path ``module.Qualified.name`` (the longest importable)."""
    parts = home.split(".")
    for end in range(len(parts), 0, -1):
        candidate = ".".join(parts[:end])
        try:
            importlib.import_module(candidate)
        except ImportError:
            continue
        return candidate
    return home


def write_api_pages(folder: Path) -> list[str]:
    """Write one page per public module into ``folder``; return the module names."""
    modules = public_modules()
    folder.mkdir(parents=True, exist_ok=True)
    for name in modules:
        _write_if_changed(folder / f"{name}.rst", module_page(name, modules))
    return modules


# --------------------------------------------------------------------------- design notes
_SECTION = re.compile(r"^## (.+)$", re.M)


def _slug(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")[:60].rstrip("-")


def split_design(design: Path, folder: Path) -> list[str]:
    """Split ``design`` at its ``##`` headings into pages under ``folder``; return their stems.

    Each section becomes a page whose ``##`` heading is its title (``#``) and whose deeper
    headings move up one level; the text before the first section opens the index page.
    """
    text = design.read_text(encoding="utf-8")
    matches = list(_SECTION.finditer(text))
    preamble = text[: matches[0].start()] if matches else text
    preamble = re.sub(r"^# .+\n", "", preamble, count=1).strip()
    stems: list[str] = []
    folder.mkdir(parents=True, exist_ok=True)
    for index, match in enumerate(matches):
        end = matches[index + 1].start() if index + 1 < len(matches) else len(text)
        body = text[match.start() : end]
        body = re.sub(r"^#(#+) ", r"\1 ", body, flags=re.M)
        stem = f"{index:02d}-{_slug(match.group(1))}"
        stems.append(stem)
        note = (
            "```{note}\nThis page is a section of `docs/DESIGN.md`, included when the docs "
            "are built.\n```\n\n"
        )
        first, _, rest = body.partition("\n")
        _write_if_changed(folder / f"{stem}.md", f"{first}\n\n{note}{rest}")
    toc = "\n".join(stems)
    index_page = (
        f"# Design notes\n\n{preamble}\n\n"
        "These pages are `docs/DESIGN.md`, one section per page, split when the docs are built "
        "(edit DESIGN.md, not these pages).\n\n"
        f"```{{toctree}}\n:maxdepth: 1\n\n{toc}\n```\n"
    )
    _write_if_changed(folder / "index.md", index_page)
    return stems


# ------------------------------------------------------------------------------ notebooks
def copy_notebooks(notebooks: Path, folder: Path, srcdir: Path) -> list[str]:
    """Copy every ``*.ipynb`` of ``notebooks`` into ``folder``; write the tutorials page.

    The tutorials page lists each page of :data:`OPTIONAL_PAGES` that exists in ``srcdir``,
    then the notebooks in name order. Returns the notebooks' stems.
    """
    folder.mkdir(parents=True, exist_ok=True)
    stems = []
    wanted = {path.name for path in notebooks.glob("*.ipynb")}
    for stale in folder.glob("*.ipynb"):
        if stale.name not in wanted:
            stale.unlink()
    for path in sorted(notebooks.glob("*.ipynb")):
        target = folder / path.name
        if not target.exists() or target.read_bytes() != path.read_bytes():
            shutil.copyfile(path, target)
        stems.append(path.stem)
    pages = [f"/{page}" for page in OPTIONAL_PAGES if (srcdir / f"{page}.md").exists()]
    entries = "\n".join([*pages, *(f"notebooks/{stem}" for stem in stems)])
    tutorials = (
        "# Tutorials and notebooks\n\n"
        "The notebooks of `notebooks/`, shown with the outputs stored in them (the test suite "
        "executes them; the docs build does not).\n\n"
        f"```{{toctree}}\n:maxdepth: 1\n\n{entries}\n```\n"
    )
    _write_if_changed(folder.parent / "tutorials.md", tutorials)
    return stems


def _write_if_changed(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` unless it holds it already (Sphinx re-reads changed files)."""
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def generate(app: Sphinx) -> None:
    """Write ``_generated/`` (API pages, design pages, notebooks) under the source folder."""
    srcdir = Path(app.srcdir)
    repo = srcdir.parent
    generated = srcdir / "_generated"
    write_api_pages(generated / "api")
    split_design(srcdir / "DESIGN.md", generated / "design")
    copy_notebooks(repo / "notebooks", generated / "notebooks", srcdir)


# ------------------------------------------------------------------ re-exported references
def resolve_reexport(
    app: Sphinx, env: BuildEnvironment, node: pending_xref, contnode: nodes.Element
) -> nodes.Element | None:
    """Resolve a Python reference to a re-exported name at the object's home, when it has one."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    candidates = [target]
    module = node.get("py:module")
    if module and not target.startswith(f"{PACKAGE}."):
        candidates.insert(0, f"{module}.{target}")
    for candidate in candidates:
        home = _import_home(candidate)
        if home is None or home == candidate:
            continue
        domain = env.get_domain("py")
        new = node.deepcopy()
        new["reftarget"] = home
        new["refspecific"] = False
        resolved = domain.resolve_xref(
            env, node["refdoc"], app.builder, node["reftype"], home, new, contnode
        )
        if resolved is not None:
            return resolved
    return None


@functools.cache
def _import_home(dotted: str) -> str | None:
    """The home of the object at ``dotted`` (``package.Name``), or None when it does not import."""
    module_name, _, attribute = dotted.rpartition(".")
    if not module_name.startswith(PACKAGE):
        return None
    try:
        module = importlib.import_module(module_name)
    except ImportError:
        return None
    obj = getattr(module, attribute, None)
    if obj is None or isinstance(obj, ModuleType):
        return None
    return _home(obj, dotted)


# ------------------------------------------------------- unqualified names in annotations
def qualify_references(app: Sphinx, doctree: nodes.document) -> None:
    """Point each unqualified Python reference at the object its module's namespace names.

    Sphinx resolves the names of a signature's annotations (``Array``, ``type``) by suffix
    when they are not found as written, so a name that several modules define has several
    targets. The module that wrote the annotation knows which one it meant: its own
    namespace. A builtin (``type``, ``float``) is looked up as written, not by suffix.
    """
    for node in doctree.findall(pending_xref):
        # the Python domain searches by suffix whenever the attribute is present, even False
        if node.get("refdomain") != "py" or not node.hasattr("refspecific"):
            continue
        target = node.get("reftarget", "")
        module = node.get("py:module")
        if not target or "." in target or not module:
            continue
        home = _name_in_module(module, target)
        if home is not None:
            node["reftarget"] = home
            del node["refspecific"]
        elif hasattr(builtins, target):
            del node["refspecific"]


@functools.cache
def _name_in_module(module_name: str, name: str) -> str | None:
    """The documented path of ``name`` as ``module_name``'s namespace binds it, or None."""
    try:
        module = importlib.import_module(module_name)
    except ImportError:
        return None
    if not hasattr(module, name):
        return None
    obj = getattr(module, name)
    defined, imported = _source_definitions(module)
    if _has_home(obj) and getattr(obj, "__module__", "").startswith(f"{PACKAGE}."):
        return _home(obj, f"{module_name}.{name}")
    if name in defined:  # defined here, an alias such as ``Array = np.ndarray`` among them
        return f"{module_name}.{name}"
    source = imported.get(name)
    if source and source.startswith(f"{PACKAGE}."):
        return _name_in_module(*source.rsplit(".", 1)) or source
    return None


# ------------------------------------------------------------ napoleon and doc comments
_PROSE_BEFORE_COLON = re.compile(r"^[^:`\[\]]*\s[^:`\[\]]*:\s")


def keep_prose_first_line(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """Stop napoleon reading ``prose: more prose`` on an attribute's first line as its type.

    Napoleon takes ``TYPE: description`` on the first line of a data or attribute docstring
    for an inline type; the doc comments here are sentences (``Absolute tolerance of the
    solver [rad, m, A, ...]: 1000x below ...``). A leading empty line turns that parse off.
    """
    if what in ("data", "attribute") and lines and _PROSE_BEFORE_COLON.match(lines[0]):
        lines.insert(0, "")


_DIRECTIVE_OR_LITERAL = re.compile(r"^\s*\.\. [\w:-]+::|::\s*$")
_INLINE_QUOTED = re.compile(r"(``.+?``|`[^`]*`)")
_BAR = re.compile(r"(?<!\\)\|")


def escape_absolute_values(
    app: Sphinx | None, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """Escape the bars of ``|q̇|`` (an absolute value) in running text of a docstring.

    The docstrings write absolute values and norms as in the paper, ``|e_i|``; to
    reStructuredText ``|word|`` is a substitution reference, an error when none is defined.
    Left alone: text in backquotes (literals, roles, ``:math:``), the content of directives
    (``.. math::``) and literal blocks (after ``::``), and table or line-block rows.
    """
    block_indent: int | None = None
    for index, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if block_indent is not None:
            if not stripped or indent > block_indent:
                continue
            block_indent = None
        if _DIRECTIVE_OR_LITERAL.search(line):
            block_indent = indent
        if "|" not in line or stripped.startswith(("|", "+")):
            continue
        parts = _INLINE_QUOTED.split(line)
        lines[index] = "".join(
            part if i % 2 else _BAR.sub(r"\\|", part) for i, part in enumerate(parts)
        )


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the generation step, the reference rules and the docstring guard."""
    app.setup_extension("sphinx.ext.napoleon")
    app.connect("builder-inited", generate)
    app.connect("missing-reference", resolve_reexport)
    app.connect("doctree-read", qualify_references)
    app.connect("autodoc-process-docstring", keep_prose_first_line, priority=100)
    app.connect("autodoc-process-docstring", escape_absolute_values, priority=100)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
