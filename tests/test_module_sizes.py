"""Issue 19's bound on module size: no source file of the package is over 500 lines."""

from __future__ import annotations

from pathlib import Path

import rled_control

#: the bound of issue 19 ("no module over ~500 lines except generated code"); the package
#: holds no generated code (the regressor's is written to the cache, not into the tree)
MAX_LINES = 500


def test_no_source_file_of_the_package_is_over_500_lines() -> None:
    """Every .py, .cpp and .hpp file under rled_control/ has at most MAX_LINES lines."""
    root = Path(rled_control.__file__).parent
    files = [p for suffix in ("*.py", "*.cpp", "*.hpp") for p in root.rglob(suffix)]
    assert len(files) > 100  # the package's own files were found
    sizes = {
        str(p.relative_to(root)): len(p.read_text(encoding="utf-8").splitlines()) for p in files
    }
    over = {name: lines for name, lines in sorted(sizes.items()) if lines > MAX_LINES}
    assert not over, f"modules over {MAX_LINES} lines (split them by concept): {over}"
