"""Execute the tutorials' Python code blocks, in order, so the docs never rot."""

import os
import re
from pathlib import Path

import matplotlib
import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = [ROOT / "README.md", *sorted((ROOT / "docs" / "tutorials").glob("*.md"))]
FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
NEEDS = re.compile(r"<!-- needs data: (\S+) -->")  # a tutorial on data that may be absent


@pytest.fixture
def registries_restored():
    """Tasks, optimisers and agents a tutorial registers (tutorial 07) do not outlive it."""
    from activetouch.search.registry import optimiser_names, unregister_optimiser
    from activetouch.tasks.agents import agent_names, unregister_agent
    from activetouch.tasks.registry import task_names, unregister_task

    tasks, optimisers, agents = set(task_names()), set(optimiser_names()), set(agent_names())
    yield
    for name in set(agent_names()) - agents:
        unregister_agent(name)
    for name in set(task_names()) - tasks:
        unregister_task(name)
    for name in set(optimiser_names()) - optimisers:
        unregister_optimiser(name)


@pytest.mark.parametrize("path", TUTORIALS, ids=[p.name for p in TUTORIALS])
def test_tutorial_runs(path, tmp_path, beside_shared, shared_data, registries_restored):
    matplotlib.use("Agg")
    blocks = FENCE.findall(path.read_text())
    assert blocks, f"{path.name} has no python code blocks"
    # run from a scratch folder that sees the shared data where the project root does
    work = tmp_path / "work"
    beside_shared(work)
    for need in NEEDS.findall(path.read_text()):
        if not (work / need).exists():
            pytest.skip(f"{path.name} needs {need}, which is not there")
    namespace = {"__name__": "__tutorial__"}
    for i, code in enumerate(blocks):
        if "../shared/" in code and not (work / ".." / "shared").is_dir():
            shared_data()  # skips the rest, naming where the shared data were looked for
        try:
            exec(compile(code, f"{path.name}[block {i + 1}]", "exec"), namespace)
        except Exception as exc:  # pragma: no cover - the message is the point
            raise AssertionError(f"{path.name}, code block {i + 1} failed: {exc!r}") from exc
    assert os.getcwd() == str(work)
