"""The notebooks run from top to bottom without error, in a kernel of this interpreter.

Each notebook is executed with nbclient (kernel ``python3``) in its own folder. jupyter_client
starts a ``python3`` kernel whose argv names ``python`` with this process's interpreter, so
the kernel must report the same ``sys.executable`` as the test (the venv's python).
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import nbformat
import numpy as np
import pytest
from nbclient import NotebookClient

from rled_control import ArmModel
from rled_control.design.path_rules import rule_zones

REPO = Path(__file__).resolve().parent.parent
TIMEOUT = 600  # [s] per cell


def execute(path: Path) -> nbformat.NotebookNode:
    """Run a notebook in its folder with the python3 kernel; return the executed copy."""
    notebook = nbformat.read(path, as_version=4)
    client = NotebookClient(
        notebook,
        kernel_name="python3",
        timeout=TIMEOUT,
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute(env={**os.environ, "MPLBACKEND": "Agg"})
    return notebook


def _displayed(notebook: nbformat.NotebookNode) -> list[dict]:
    """The data of every output of the code cells (asserting that none is an error)."""
    shown = []
    for cell in notebook.cells:
        if cell.cell_type != "code":
            continue
        for output in cell.get("outputs", []):
            assert output["output_type"] != "error", output
            shown.append(output.get("data", {}))
    return shown


def _text(cell: nbformat.NotebookNode) -> str:
    return "".join(
        output.get("text", "")
        for output in cell.get("outputs", [])
        if output["output_type"] == "stream"
    )


@pytest.fixture(scope="module")
def paper_notebook() -> nbformat.NotebookNode:
    """notebooks/01_paper_reproduction.ipynb, executed once."""
    return execute(REPO / "notebooks" / "01_paper_reproduction.ipynb")


@pytest.mark.slow
def test_paper_notebook_runs_in_this_interpreter(paper_notebook: nbformat.NotebookNode) -> None:
    """The kernel that ran the notebook is this test's (venv) interpreter."""
    printed = "\n".join(_text(cell) for cell in paper_notebook.cells if cell.cell_type == "code")
    executables = [
        line.split(" ", 1)[1] for line in printed.splitlines() if line.startswith("python ")
    ]
    assert executables, "the notebook prints `python <sys.executable>`"
    assert Path(executables[0]).resolve() == Path(sys.executable).resolve()


@pytest.mark.slow
def test_paper_notebook_shows_all_figures(paper_notebook: nbformat.NotebookNode) -> None:
    """Every code cell ran without error, and Figs. 3-6 plus 4 estimate figures are images."""
    images = sum("image/png" in data for data in _displayed(paper_notebook))
    assert images == 8


@pytest.mark.slow
def test_paper_notebook_reports_both_cases(paper_notebook: nbformat.NotebookNode) -> None:
    """The summary cell prints the converged error of both paper cases."""
    printed = "\n".join(_text(cell) for cell in paper_notebook.cells if cell.cell_type == "code")
    assert "paper_case1" in printed and "paper_case2" in printed
    assert printed.count("within 1 mm") == 2 and "never" not in printed


@pytest.fixture(scope="module")
def any_urdf_notebook() -> nbformat.NotebookNode:
    """notebooks/02_any_urdf.ipynb, executed once."""
    return execute(REPO / "notebooks" / "02_any_urdf.ipynb")


@pytest.mark.slow
def test_any_urdf_notebook_regulates_and_embeds_the_playback(
    any_urdf_notebook: nbformat.NotebookNode,
) -> None:
    """The UR5 notebook runs without error, converges to 1 mm, plots, and embeds the player.

    Four figures are PNG outputs (the UR5's three, the UR10's two ‖e‖(t)); both playbacks are
    HTML iframes holding the self-contained meshcat page (the same one ``to_html`` writes).
    """
    shown = _displayed(any_urdf_notebook)
    images = sum("image/png" in data for data in shown)
    html = [data["text/html"] for data in shown if "text/html" in data]
    assert images == 4
    assert len(html) == 2
    assert all("<iframe srcdoc=" in page and "meshcat" in page.lower() for page in html)
    printed = "\n".join(_text(cell) for cell in any_urdf_notebook.cells if cell.cell_type == "code")
    assert "within 1 mm" in printed
    within = [line for line in printed.splitlines() if line.startswith("within 1 mm")]
    assert within and "never" not in within[0]


def _code_cell(notebook: nbformat.NotebookNode, marker: str) -> nbformat.NotebookNode:
    """The one code cell whose source contains ``marker``."""
    cells = [c for c in notebook.cells if c.cell_type == "code" and marker in c.source]
    assert len(cells) == 1, f"{len(cells)} code cells contain {marker!r}"
    return cells[0]


def _summary_blocks(printed: str) -> dict[str, dict[str, str]]:
    """``== label`` blocks of summary rows (``name   value``), by label and row name."""
    blocks: dict[str, dict[str, str]] = {}
    for block in printed.split("== ")[1:]:
        label, *rows = block.strip().splitlines()
        blocks[label] = dict(re.split(r"\s{2,}", row.strip(), maxsplit=1) for row in rows)
    return blocks


@pytest.mark.slow
def test_any_urdf_notebook_path_goes_round_the_limit(
    any_urdf_notebook: nbformat.NotebookNode,
) -> None:
    """The UR10 section: a move of ≥ 1 m that the path-less law misses and the path makes.

    From the executed cells' own outputs: the move is at least 1 m; without the path the run
    ends not reached, held at a joint limit (reason ``joint_limit``), with no reference path
    and never within 1 mm; with the path it is reached, its final ‖e‖ is within 1 mm, its
    summary names the path's kind (straight or planned), T* and planning time, and it settles
    no earlier than T* (X_r reaches X_d only then). The path-less run ends with a joint in
    the rules' barrier zones (``rule_zones``), the path's goal with none. The last playback
    draws the planned path (its legend's ghost entry, which the page has exactly when it has
    the ghost's nodes); the UR5's, without ``planned_path=``, does not.
    """
    printed = _text(_code_cell(any_urdf_notebook, "path=path"))
    move = re.search(r"^move ([0-9.]+) m$", printed, re.MULTILINE)
    assert move and float(move.group(1)) >= 1.0
    blocks = _summary_blocks(printed)
    plain = blocks["without the path (path=False)"]
    planned = blocks["with the planned path"]
    assert plain["target"].startswith("NOT REACHED (joint_limit)")
    assert plain["within 1 mm"] == "never"
    assert plain["reference path"].startswith("none")
    assert float(plain["final |e|"].split()[0]) > 1e-3
    assert planned["target"] == "reached"
    assert float(planned["final |e|"].split()[0]) <= 1e-3
    kind = re.fullmatch(
        r"(straight|planned), arrives at X_d at T\* = ([0-9.e+-]+) s "
        r"\(planned in ([0-9.e+-]+) s\)",
        planned["reference path"],
    )
    assert kind, planned["reference path"]
    end_time, planning_time = float(kind.group(2)), float(kind.group(3))
    assert end_time > 0.0 and planning_time > 0.0
    settled = re.fullmatch(r"from t = ([0-9.e+-]+) s", planned["within 1 mm"])
    assert settled and float(settled.group(1)) >= end_time
    joints = _text(_code_cell(any_urdf_notebook, "the path's goal")).splitlines()
    rows = {line[:16].strip(): np.array(line[16:].split(), float) for line in joints[1:4]}
    zones = rule_zones(ArmModel.from_example_robot_data("ur10_limited", tip="tool0"))
    assert zones is not None

    def inside_a_zone(q: np.ndarray) -> np.ndarray:
        return np.minimum(q - zones.lower, zones.upper - q) < zones.width

    assert inside_a_zone(rows["path-less, end"]).any()
    assert not inside_a_zone(rows["the path's goal"]).any()
    pages = [data["text/html"] for data in _displayed(any_urdf_notebook) if "text/html" in data]
    ghost = "planned path q<sub>p</sub>(t): ghost arm"
    assert ghost in pages[-1] and ghost not in pages[0]


@pytest.fixture(scope="module")
def sweep_notebook() -> nbformat.NotebookNode:
    """notebooks/03_robustness_sweep.ipynb, executed once (24 runs on 2 worker processes)."""
    return execute(REPO / "notebooks" / "03_robustness_sweep.ipynb")


@pytest.mark.slow
def test_sweep_notebook_runs_and_shows_the_report_figures(
    sweep_notebook: nbformat.NotebookNode,
) -> None:
    """The sweep notebook runs without error, prints the table and shows three figures."""
    images = sum("image/png" in data for data in _displayed(sweep_notebook))
    assert images == 3
    printed = "\n".join(_text(cell) for cell in sweep_notebook.cells if cell.cell_type == "code")
    assert "24 runs: {'ok': 24}" in printed


@pytest.mark.slow
def test_sweep_notebook_text_matches_its_results(sweep_notebook: nbformat.NotebookNode) -> None:
    """The facts the closing text states are the ones the executed sweep printed."""
    printed = "\n".join(_text(cell) for cell in sweep_notebook.cells if cell.cell_type == "code")
    assert "diverged or failed runs: 0" in printed
    assert "paper: median settling time grows with the error: True" in printed
    assert "theta_J stayed in its bounds in every run: True" in printed
    assert "every run that missed is still converging: True" in printed
    assert "not reached, by base and reason: {('paper', 'still_converging')" in printed
    over = next(line for line in printed.splitlines() if "above the motors' rated current" in line)
    assert not over.split(": ")[1].startswith("0 of")
    collisions = next(line for line in printed.splitlines() if line.startswith("self-collisions"))
    # "The self-collisions printed above, if any, are UR5 runs ..." (the paper is not checked)
    assert collisions.startswith("self-collisions: [")
    assert "'paper'" not in collisions and (collisions.endswith("[]") or "'ur5'" in collisions)
    assert "not checked for self-collision: ['paper']" in printed


@pytest.fixture(scope="module")
def comparison_notebook() -> nbformat.NotebookNode:
    """notebooks/04_controller_comparison.ipynb, executed once."""
    return execute(REPO / "notebooks" / "04_controller_comparison.ipynb")


@pytest.mark.slow
def test_comparison_notebook_shows_the_comparison_figures(
    comparison_notebook: nbformat.NotebookNode,
) -> None:
    """The comparison notebook runs without error, shows 3 overlay figures and both tables.

    The tables mark the oracle; on the slow-motor arm SP-ID reaches the target.
    """
    shown = _displayed(comparison_notebook)
    images = sum("image/png" in data for data in shown)
    markdown = [data["text/markdown"] for data in shown if "text/markdown" in data]
    assert images == 3
    assert len(markdown) == 2 and all("ta_pd (ORACLE: reads the true model)" in t for t in markdown)
    printed = "\n".join(
        _text(cell) for cell in comparison_notebook.cells if cell.cell_type == "code"
    )
    spid = next(line for line in printed.splitlines() if line.startswith("spid "))
    assert "reached True" in spid


@pytest.fixture(scope="module")
def your_controller_notebook() -> nbformat.NotebookNode:
    """notebooks/05_your_controller.ipynb, executed once."""
    return execute(REPO / "notebooks" / "05_your_controller.ipynb")


@pytest.mark.slow
def test_your_controller_notebook_runs_the_plugin_everywhere(
    your_controller_notebook: nbformat.NotebookNode,
) -> None:
    """The tutorial runs without error: its plug-in on the paper case, a UR5 and a sweep.

    The controller of ``examples/task_space_pd.py`` appears in both comparisons (which show
    the error figure) and in every row of the sweep, beside SP-ID; the file stays small.
    """
    shown = _displayed(your_controller_notebook)
    images = sum("image/png" in data for data in shown)
    markdown = [data["text/markdown"] for data in shown if "text/markdown" in data]
    assert images == 1
    assert len(markdown) == 3 and all("task_space_pd" in text for text in markdown)
    printed = "\n".join(
        _text(cell) for cell in your_controller_notebook.cells if cell.cell_type == "code"
    )
    assert "8 runs: {'ok': 8}" in printed
    lines = int(printed.split("task_space_pd.py: ")[1].split(" ")[0])
    assert lines <= 45
    for case in ("paper", "ur5"):
        pd_line = next(
            line for line in printed.splitlines() if line.startswith(f"{case} task_space_pd")
        )
        assert "reached True" in pd_line
