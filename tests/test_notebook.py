"""examples/quickstart.ipynb: stored without outputs, and runs top to bottom in a fresh kernel."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "quickstart.ipynb"
KERNEL_ENV = {"MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1"}
CELL_TIMEOUT = 180  # [s] per cell; the slowest (the pick-up) takes about 15 s


def test_the_notebook_is_stored_without_outputs():
    nb = json.loads(NOTEBOOK.read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code, "no code cells"
    for k, cell in enumerate(code):
        assert cell.get("outputs") == [], (
            f"code cell {k} has outputs (clear them before committing)"
        )
        assert cell.get("execution_count") is None, f"code cell {k} has an execution count"
    assert set(nb["metadata"]) <= {"kernelspec", "language_info"}, nb["metadata"]


@pytest.mark.sim
@pytest.mark.slow
def test_the_notebook_runs_top_to_bottom(tmp_path):
    try:  # all three are in the test extra: the test skips only where one is not installed
        import ipykernel  # noqa: F401  (the kernel the notebook runs in)
        import nbformat
        from jupyter_client.kernelspec import KernelSpec, KernelSpecManager
        from jupyter_client.manager import AsyncKernelManager
        from nbclient import NotebookClient
    except ImportError as exc:
        pytest.skip(f"running the notebook needs nbformat, nbclient and ipykernel: {exc}")

    class ThisInterpreter(KernelSpecManager):
        """A python3 kernel on this interpreter, whatever kernels are installed elsewhere."""

        def get_kernel_spec(self, kernel_name: str) -> KernelSpec:
            return KernelSpec(
                argv=[sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                display_name="Python 3",
                language="python",
                env=KERNEL_ENV,
            )

    nb = nbformat.read(NOTEBOOK, as_version=4)
    km = AsyncKernelManager(kernel_name="python3", kernel_spec_manager=ThisInterpreter())
    client = NotebookClient(
        nb, km=km, timeout=CELL_TIMEOUT, resources={"metadata": {"path": str(tmp_path)}}
    )
    # raises CellExecutionError (the cell and its traceback) on an error; cleanup_kc: shut the
    # kernel down and close its channels afterwards (NotebookClient leaves alone a km it got)
    client.execute(cleanup_kc=True)
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert not [o for o in outputs if o.output_type == "error"]
    assert "Traceback" not in text
    figures = [o for o in outputs if o.output_type == "display_data" and "image/png" in o.data]
    assert len(figures) == 4, text
    assert "no pose is reachable" not in text
    assert "along the cloth from the nearest held vertex" in text
