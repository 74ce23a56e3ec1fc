"""The meshcat viewer JavaScript, patched so that multi-material DAE meshes render whole.

meshcat-python 0.3.2 bundles a viewer (``meshcat/viewer/dist/main.min.js``) whose
``merge_geometries`` flattens a Collada scene into one ``BufferGeometry``. When one of the
scene's meshes carries several materials (a ``material`` *array* with one draw group per
material, as the UR5's joint housings do), the bundled code pushes that whole array as a single
entry of the merged material list and lets ``mergeBufferGeometries`` replace the mesh's own
groups with one group per source mesh. three.js then finds an array where it expects a
material, skips the group, and the sub-mesh vanishes. Upstream meshcat PR #170 fixes this by
keeping every material and every group of every merged mesh.

:func:`patch_viewer_js` replaces that one function, by exact text match, with a version that
flattens the materials and rebuilds one group per (mesh, material) pair, offset into the merged
index. If the bundled code is not exactly the expected text (meshcat was upgraded, or the
bundle was already patched), it raises :class:`ViewerPatchError` instead of shipping a viewer
that silently drops geometry again.
"""

from __future__ import annotations

import functools
from pathlib import Path

from rled_control.errors import RLEDControlError

#: The bundled ``merge_geometries`` of meshcat-python 0.3.2's ``main.min.js``, verbatim.
ORIGINAL_MERGE_GEOMETRIES = (
    "function merge_geometries(e,t=!1){let n=[],i=[],r=e.matrix.clone();!function e(t,r){"
    'let s=r.clone().multiply(t.matrix);"Mesh"===t.type&&(t.geometry.applyMatrix4(s),'
    "i.push(t.geometry),n.push(t.material));for(let n of t.children)e(n,s)}(e,r);let s=null;"
    "return 1==i.length?(s=i[0],t&&(s.material=n[0])):i.length>1?(s=(0,"
    "three_examples_jsm_utils_BufferGeometryUtils_js__WEBPACK_IMPORTED_MODULE_2__.qf)(i,!0),"
    "t&&(s.material=n)):s=new THREE.BufferGeometry,s}"
)

#: Marker of the patched function, so a patched bundle is recognised (and never patched twice).
PATCH_MARKER = "/* rled-control: multi-material merge_geometries (cf. meshcat PR #170) */"

#: The replacement. Same signature and call conventions as the original (``e``: the root
#: object, ``t``: preserve materials); the root transform is applied as the original does.
#: ``mergeBufferGeometries`` is still called with groups on, then its one-group-per-mesh
#: layout is replaced by one group per (mesh, material) with indices into the flat list.
PATCHED_MERGE_GEOMETRIES = (
    "function merge_geometries(e,t=!1){" + PATCH_MARKER + "\n"
    "let geometries=[],materials=[],groups=[],offset=0;\n"
    "!function collect(node,parent_transform){\n"
    "  let transform=parent_transform.clone().multiply(node.matrix);\n"
    '  if("Mesh"===node.type){\n'
    "    let g=node.geometry;\n"
    "    g.applyMatrix4(transform);\n"
    "    let count=null!==g.index?g.index.count:g.attributes.position.count;\n"
    "    if(Array.isArray(node.material)){\n"
    "      let own=g.groups.length>0?g.groups:[{start:0,count:count,materialIndex:0}];\n"
    "      for(let group of own){\n"
    "        groups.push({start:offset+group.start,"
    "count:Math.min(group.count,count-group.start),"
    "materialIndex:materials.length+(group.materialIndex||0)});\n"
    "      }\n"
    "      materials.push(...node.material);\n"
    "    }else{\n"
    "      groups.push({start:offset,count:count,materialIndex:materials.length});\n"
    "      materials.push(node.material);\n"
    "    }\n"
    "    geometries.push(g);\n"
    "    offset+=count;\n"
    "  }\n"
    "  for(let child of node.children)collect(child,transform);\n"
    "}(e,e.matrix.clone());\n"
    "let s=null;\n"
    "if(geometries.length==0)return new THREE.BufferGeometry;\n"
    "s=geometries.length==1?geometries[0]:"
    "(0,three_examples_jsm_utils_BufferGeometryUtils_js__WEBPACK_IMPORTED_MODULE_2__.qf)"
    "(geometries,!0);\n"
    "if(t&&null!==s){\n"
    "  if(materials.length==1){s.material=materials[0];}\n"
    "  else{s.clearGroups();"
    "for(let group of groups)s.addGroup(group.start,group.count,group.materialIndex);"
    "s.material=materials;}\n"
    "}\n"
    "return s}"
)


class ViewerPatchError(RLEDControlError, RuntimeError):
    """The bundled viewer code is not the one the DAE patch was written for.

    Attributes:
        source: where the JavaScript came from (a file path or a description).
        expected: the snippet that had to occur exactly once.
        occurrences: how many times it occurred.
    """

    def __init__(self, source: str, expected: str, occurrences: int) -> None:
        self.source = source
        self.expected = expected
        self.occurrences = occurrences
        super().__init__(
            f"cannot patch the meshcat viewer {source}: the multi-material DAE fix expects "
            f"its merge_geometries function exactly once, found it {occurrences} time(s). "
            "meshcat was probably upgraded: check whether the new viewer still drops "
            "sub-meshes with several materials (meshcat PR #170), then update or drop "
            f"rled_control/viz/viewer_patch.py. Expected snippet: {expected[:120]}..."
        )


def bundled_viewer_path() -> Path:
    """The ``main.min.js`` that meshcat-python serves and embeds in static HTML."""
    import meshcat

    return Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"


def patch_viewer_js(source_js: str, source: str = "<string>") -> str:
    """Return ``source_js`` with ``merge_geometries`` replaced by the multi-material version.

    Args:
        source_js: the viewer bundle's text.
        source: where it came from, for the error message.

    Raises:
        ViewerPatchError: the original function does not occur exactly once (or the bundle
            is already patched).
    """
    occurrences = source_js.count(ORIGINAL_MERGE_GEOMETRIES)
    if occurrences != 1 or PATCH_MARKER in source_js:
        raise ViewerPatchError(source, ORIGINAL_MERGE_GEOMETRIES, occurrences)
    return source_js.replace(ORIGINAL_MERGE_GEOMETRIES, PATCHED_MERGE_GEOMETRIES)


@functools.cache
def bundled_viewer_js() -> str:
    """The unpatched bundled viewer JavaScript (read once)."""
    return bundled_viewer_path().read_text(encoding="utf-8")


@functools.cache
def patched_viewer_js() -> str:
    """The bundled viewer JavaScript with the DAE fix applied (computed once).

    Raises:
        ViewerPatchError: the bundled code is not the expected meshcat 0.3.2 viewer.
    """
    return patch_viewer_js(bundled_viewer_js(), str(bundled_viewer_path()))
