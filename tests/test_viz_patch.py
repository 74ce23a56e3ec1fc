"""The multi-material DAE patch of meshcat's bundled viewer: exact, local, and loud on change.

The browser half of the check (the UR5's housings appear only with the patch) is in
``test_viz_browser.py``.
"""

from __future__ import annotations

import pytest

from rled_control.viz.viewer_patch import (
    ORIGINAL_MERGE_GEOMETRIES,
    PATCH_MARKER,
    PATCHED_MERGE_GEOMETRIES,
    ViewerPatchError,
    bundled_viewer_js,
    bundled_viewer_path,
    patch_viewer_js,
    patched_viewer_js,
)


def test_bundled_viewer_has_the_function_exactly_once() -> None:
    """The installed meshcat's main.min.js holds the original merge_geometries once."""
    source = bundled_viewer_js()
    assert bundled_viewer_path().name == "main.min.js"
    assert source.count(ORIGINAL_MERGE_GEOMETRIES) == 1
    assert PATCH_MARKER not in source


def test_patch_changes_only_that_function() -> None:
    """Undoing the replacement gives back the bundle byte for byte; the marker appears once."""
    patched = patched_viewer_js()
    assert patched.count(PATCH_MARKER) == 1
    assert ORIGINAL_MERGE_GEOMETRIES not in patched
    assert patched.replace(PATCHED_MERGE_GEOMETRIES, ORIGINAL_MERGE_GEOMETRIES) == (
        bundled_viewer_js()
    )


def test_patched_function_keeps_every_material_and_group() -> None:
    """The replacement flattens material arrays and rebuilds per-material groups.

    These are the two things the bundled code gets wrong (it pushes a mesh's material array as
    one entry and keeps mergeBufferGeometries' one-group-per-mesh layout).
    """
    assert "materials.push(...node.material)" in PATCHED_MERGE_GEOMETRIES
    assert "s.clearGroups()" in PATCHED_MERGE_GEOMETRIES
    assert "n.push(t.material)" in ORIGINAL_MERGE_GEOMETRIES


@pytest.mark.parametrize(
    "change",
    ["one character edited", "function missing", "function twice", "already patched"],
)
def test_patch_fails_loudly_when_the_viewer_changes(change: str) -> None:
    """Any bundle other than the expected one raises ViewerPatchError, naming the count."""
    source = bundled_viewer_js()
    altered = {
        "one character edited": source.replace(
            ORIGINAL_MERGE_GEOMETRIES, ORIGINAL_MERGE_GEOMETRIES.replace("i.push", "i .push")
        ),
        "function missing": source.replace(ORIGINAL_MERGE_GEOMETRIES, ""),
        "function twice": source + ORIGINAL_MERGE_GEOMETRIES,
        "already patched": patched_viewer_js() + ORIGINAL_MERGE_GEOMETRIES,
    }[change]
    with pytest.raises(ViewerPatchError) as raised:
        patch_viewer_js(altered, source="test bundle")
    expected_count = {"function twice": 2, "already patched": 1}.get(change, 0)
    assert raised.value.occurrences == expected_count
    assert "test bundle" in str(raised.value) and "PR #170" in str(raised.value)
    assert isinstance(raised.value, RuntimeError)
