"""The one YAML loader of the package: PyYAML's safe loader with aliases bounded.

YAML aliases (``*name`` after ``&name``) share one node among many places, so a few kB of
nested aliases (the "billion laughs" document) stand for billions of values. PyYAML builds
them cheaply (shared objects), but anything that walks the data afterwards expands them:
validating it, or the ``repr`` of an error message (measured before this loader: a 5 kB
scenario took more than 60 s and about 3 GB before it failed).

:class:`BoundedLoader` counts, before building anything, the nodes the document stands for
once every alias is expanded (each node counted once per place it appears; shared nodes
counted by memo, so the count costs the size of the *written* document) and refuses a
document whose aliases make it larger than :data:`MAX_EXPANDED_NODES`, or that contains
itself (a recursive alias), with :class:`YAMLAliasError` (a ``yaml.YAMLError``, so the
callers' handling of malformed YAML reports it). A document without aliases is never
refused, whatever its size: its size is the file's.

The bound: the largest configuration shipped (``configs/*.yaml``) has about 200 nodes and a
sweep spec about as many; 100,000 nodes leave room for long target or waypoint lists
written with anchors, and validate in well under a second.

Every YAML read of the package (scenario files, sweep specs, ``sweep --set`` values) goes
through :func:`load_yaml` or a subclass of :class:`BoundedLoader`.
"""

from __future__ import annotations

from typing import Any

import yaml

__all__ = ["MAX_EXPANDED_NODES", "BoundedLoader", "YAMLAliasError", "load_yaml"]

#: The largest number of nodes a document's aliases may expand it to (module docstring).
MAX_EXPANDED_NODES = 100_000


class YAMLAliasError(yaml.YAMLError):
    """A YAML document whose aliases expand it beyond the bound, or that contains itself.

    Attributes:
        written_nodes: the nodes of the document as written (each shared node once).
        expanded_nodes: the nodes once every alias is expanded, counted up to ``limit + 1``
            (the count stops there), or ``None`` for a recursive alias.
        limit: :data:`MAX_EXPANDED_NODES`.
        line: the line (1-based) of the offending alias, or of the document's start.
    """

    def __init__(
        self, written_nodes: int, expanded_nodes: int | None, limit: int, line: int
    ) -> None:
        self.written_nodes = written_nodes
        self.expanded_nodes = expanded_nodes
        self.limit = limit
        self.line = line
        if expanded_nodes is None:
            text = (
                f"line {line}: a YAML alias refers to the collection that contains it (a "
                "recursive document); write the values out instead"
            )
        else:
            text = (
                f"line {line}: YAML aliases (*name) expand this document of {written_nodes} "
                f"nodes to more than {limit:,} nodes, the most accepted (a 'billion laughs' "
                "document?): write the values out, or use fewer nested aliases"
            )
        self.problem = text
        super().__init__(text)


def _expanded_size(root: yaml.Node, limit: int) -> tuple[int, int, bool]:
    """(expanded node count capped just above ``limit``, written node count, any alias).

    Iterative (no recursion limit on deeply nested documents); memoised by node identity, so
    shared (aliased) nodes are sized once. Raises :class:`YAMLAliasError` on a cycle.
    """
    sizes: dict[int, int] = {}
    on_path: set[int] = set()
    shared = False
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        identity = id(node)
        if not children_done:
            if identity in sizes:
                shared = True
                continue
            if identity in on_path:
                raise YAMLAliasError(len(sizes), None, limit, node.start_mark.line + 1)
            on_path.add(identity)
            stack.append((node, True))
            for child in _children(node):
                if id(child) in on_path:
                    raise YAMLAliasError(len(sizes), None, limit, child.start_mark.line + 1)
                stack.append((child, False))
            continue
        on_path.discard(identity)
        total = 1 + sum(sizes[id(child)] for child in _children(node))
        sizes[identity] = min(total, limit + 1)
    return sizes[id(root)], len(sizes), shared


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [item for pair in node.value for item in pair]
    return []


class BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses documents its aliases expand beyond a bound.

    See the module docstring; the check runs on the composed node graph, before any Python
    object is built.
    """

    #: the bound on the expanded document (nodes)
    max_expanded_nodes: int = MAX_EXPANDED_NODES

    def construct_document(self, node: yaml.Node) -> Any:
        """Check the document's expanded size, then build it as the safe loader does."""
        expanded, written, shared = _expanded_size(node, self.max_expanded_nodes)
        if shared and expanded > self.max_expanded_nodes:
            raise YAMLAliasError(
                written, expanded, self.max_expanded_nodes, node.start_mark.line + 1
            )
        return super().construct_document(node)

    def get_single_data(self) -> Any:
        """The document's data; a document nested too deeply for the parser is a YAMLError."""
        try:
            return super().get_single_data()
        except RecursionError:
            raise yaml.YAMLError(
                "the YAML document is nested too deeply to read (collections inside "
                "collections hundreds of levels deep)"
            ) from None


def load_yaml(text: str) -> Any:
    """Parse YAML text with :class:`BoundedLoader` (safe tags only, aliases bounded).

    Raises:
        yaml.YAMLError: malformed YAML, or :class:`YAMLAliasError` (see the module docstring).
    """
    return yaml.load(text, Loader=BoundedLoader)  # noqa: S506 (a SafeLoader subclass)
