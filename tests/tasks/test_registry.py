"""The task registry: built-ins, users' own by registration, module:NAME or entry point."""

from importlib.metadata import EntryPoint

import pytest

import activetouch.tasks.registry as registry
from activetouch.tasks.perception import CURVATURE, CurvatureTask
from activetouch.tasks.registry import (
    TaskDefinition,
    make_task,
    register_task,
    task_definition,
    task_names,
    unregister_task,
)


def test_built_in_definitions():
    assert task_names()[:3] == ("curvature", "orientation", "contour")
    contour = task_definition("contour")
    assert contour.data_name == "orientation" and contour.cost == "weights"
    assert contour.bench is None and task_definition("curvature").bench == "curvature"
    assert task_definition("orientation").labels == ("position", "angle")


def test_unknown_and_duplicate_names():
    with pytest.raises(ValueError, match="unknown task 'pouring'; choose from curvature"):
        task_definition("pouring")
    with pytest.raises(ValueError, match="already registered"):
        register_task(TaskDefinition("curvature", CurvatureTask))
    with pytest.raises(ValueError, match="cost must be"):
        TaskDefinition("x", CurvatureTask, cost="money")
    with pytest.raises(ValueError, match="cannot load task 'no_such_module:X'"):
        task_definition("no_such_module:X")


CHEAP = TaskDefinition("cheap-curvature", lambda c, **kw: CurvatureTask(c=c, max_steps=5, **kw))


def test_registering_and_module_names():
    register_task(CHEAP)
    try:
        assert "cheap-curvature" in task_names()
        assert make_task("cheap-curvature", c=0.2).max_steps == 5
    finally:
        unregister_task("cheap-curvature")
    assert "cheap-curvature" not in task_names()
    assert task_definition(f"{__name__}:CHEAP") is CHEAP


def test_entry_points_are_discovered(monkeypatch):
    point = EntryPoint("cheap", f"{__name__}:CHEAP", registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "entry_points", lambda group: [point] * (group == point.group))
    monkeypatch.setattr(registry, "_loaded", False)
    monkeypatch.setattr(registry, "_REGISTRY", {})
    assert set(task_names()) >= {"curvature", "contour", "cheap-curvature"}
    assert task_definition("curvature") is CURVATURE


def test_a_factory_must_build_a_task():
    with pytest.raises(TypeError, match="not a Task"):
        TaskDefinition("bad", lambda **kw: object()).make()
