"""The notebooks run from top to bottom without error, in a kernel of this interpreter.

Each notebook is executed with nbclient (kernel ``python3``) in its own folder. jupyter_client
starts a ``python3`` kernel whose argv names ``python`` with this process's interpreter, so
the kernel must report the same ``sys.executable`` as the test (the venv's python).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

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

    Three figures are PNG outputs; the last cell's output is an HTML iframe holding the
    self-contained meshcat page (the same one ``to_html`` writes).
    """
    shown = _displayed(any_urdf_notebook)
    images = sum("image/png" in data for data in shown)
    html = [data["text/html"] for data in shown if "text/html" in data]
    assert images == 3
    assert html and "<iframe srcdoc=" in html[-1] and "meshcat" in html[-1].lower()
    printed = "\n".join(_text(cell) for cell in any_urdf_notebook.cells if cell.cell_type == "code")
    assert "within 1 mm" in printed
    within = [line for line in printed.splitlines() if line.startswith("within 1 mm")]
    assert within and "never" not in within[0]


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
    assert collisions == "self-collisions: []"  # "No UR5 run here brings two of its links ..."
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
