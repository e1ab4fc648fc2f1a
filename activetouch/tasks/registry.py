"""The task registry: every task by name, with what it needs to be built, collected and tapped.

A :class:`TaskDefinition` says how to build a task and what it rests on:
its simulated scene and collection protocol (the offline data), the labels
of its recordings, and the rig bench it taps online. The command line, task
specs, datasets, collection and online learning look tasks up here, so
adding a task is one module with a :class:`TaskDefinition` that is
registered (:func:`register_task`), in this
package or in a user's own, or is named ``module:DEFINITION`` wherever a
task name goes. A user's package can also declare its
definitions as entry points of the group ``activetouch.tasks`` (each entry
point loads a :class:`TaskDefinition`, or a callable returning one), found
on first look-up.

Examples
--------
>>> "curvature" in task_names()
True
>>> task_definition("pouring")
Traceback (most recent call last):
...
ValueError: unknown task 'pouring'; choose from curvature, orientation, contour, edge
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from activetouch.tasks.task import Task

ENTRY_POINT_GROUP = "activetouch.tasks"
"""The entry-point group a package declares its task definitions in."""

_BUILTIN_MODULES = (
    "activetouch.tasks.perception",
    "activetouch.tasks.contour",
    "activetouch.tasks.edge",
)


@dataclass(frozen=True)
class TaskDefinition:
    """A task by name: how to build it and what it needs from data and rigs.

    Parameters
    ----------
    name : str
        The task's name (command line, task specs, trial logs).
    build : callable
        ``build(seed=..., cache=..., **options) -> Task``; also receives the
        cost keyword (``cost``) when given.
    summary : str
        One line for help texts.
    cost : {"c", "weights"}
        How the task's reward is weighted: a decision-time cost ``c``, or
        the three weights ``(a, b, g)`` of eq. 4.1.
    threshold_high : float
        Upper end of the threshold range when the command line sets only its
        lower end.
    data : str, optional
        Name of the data set the task learns from (its own name by default);
        several tasks may share one.
    scene : callable, optional
        ``scene() -> (Scene, poses)``: the simulated objects and their
        reference poses, for simulated data.
    protocol : callable, optional
        ``protocol(poses) -> Protocol``: where and how the taps are collected.
    labels : tuple of str
        Labels its recordings must carry.
    bench : str, optional
        The rig file section of the bench it taps online; ``None`` if it does
        not learn on a rig.
    bench_schema : callable, optional
        ``bench_schema(section) -> Bench``: reads and checks that section
        (a :class:`~activetouch.hardware.rig.RigSection`); needed with
        ``bench`` unless another definition supplies the same section's schema.
    """

    name: str
    build: Callable[..., Task]
    summary: str = ""
    cost: str = "c"
    threshold_high: float = 0.999
    data: str | None = None
    scene: Callable[[], tuple[Any, Any]] | None = None
    protocol: Callable[[Any], Any] | None = None
    labels: tuple[str, ...] = ()
    bench: str | None = None
    bench_schema: Callable[[Any], Any] | None = None

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("-", "").replace("_", "").isalnum():
            raise ValueError(f"a task name is letters, digits, - and _, got {self.name!r}")
        if self.cost not in ("c", "weights"):
            raise ValueError(f"cost must be 'c' or 'weights', got {self.cost!r}")
        if not callable(self.build):
            raise TypeError(f"build must be callable, got {type(self.build).__name__}")
        if self.bench_schema is not None and self.bench is None:
            raise ValueError(f"task {self.name!r} has a bench_schema but no bench section")

    @property
    def data_name(self) -> str:
        """Name of the data set the task learns from."""
        return self.data or self.name

    def make(
        self,
        c: float = 0.1,
        weights: tuple[float, float, float] = (0.001, 0.001, 0.001),
        **options: Any,
    ) -> Task:
        """Build the task; ``c`` or ``weights`` (whichever its :attr:`cost` is) sets the reward."""
        if self.cost == "c":
            task = self.build(c=c, **options)
        else:
            a, b, g = weights
            task = self.build(a=a, b=b, g=g, **options)
        if not isinstance(task, Task):
            raise TypeError(f"task {self.name!r} built a {type(task).__name__}, not a Task")
        return task


def entry_points(group: str) -> Any:
    """The installed entry points of ``group``.

    ``importlib.metadata`` is imported here, on first look-up: it imports
    ``email`` and with it ``socket``, which importing a task must not.
    """
    from importlib import metadata

    return metadata.entry_points(group=group)


_REGISTRY: dict[str, TaskDefinition] = {}
_loaded = False


def register_task(definition: TaskDefinition, replace: bool = False) -> TaskDefinition:
    """Add a task definition; a second one of the same name is an error unless ``replace``."""
    if not isinstance(definition, TaskDefinition):
        raise TypeError(f"register a TaskDefinition, got {type(definition).__name__}")
    old = _REGISTRY.get(definition.name)
    if old is not None and old is not definition and not replace:
        raise ValueError(f"a task named {definition.name!r} is already registered")
    _REGISTRY[definition.name] = definition
    return definition


def unregister_task(name: str) -> None:
    """Remove a task definition (tests, interactive sessions)."""
    _REGISTRY.pop(name, None)


def _load() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    for module in _BUILTIN_MODULES:
        for definition in importlib.import_module(module).DEFINITIONS:
            _REGISTRY.setdefault(definition.name, definition)
    for point in entry_points(group=ENTRY_POINT_GROUP):
        loaded = point.load()
        definition = loaded if isinstance(loaded, TaskDefinition) else loaded()
        if definition.name not in _REGISTRY:
            register_task(definition)


def task_names() -> tuple[str, ...]:
    """Names of every registered task, built-in ones first (``module:NAME`` ones left out)."""
    _load()
    return tuple(n for n in _REGISTRY if ":" not in n)


def task_definition(name: str) -> TaskDefinition:
    """The definition of task ``name``, or ``ValueError`` listing the known ones.

    A name ``module:ATTRIBUTE`` imports ``module`` and takes its
    :class:`TaskDefinition` ``ATTRIBUTE``, registered under that name, so a
    user's module works where a task name does (also in worker processes).
    """
    _load()
    if name in _REGISTRY:
        return _REGISTRY[name]
    module, sep, attribute = name.partition(":")
    if sep and module and attribute:
        try:
            found = getattr(importlib.import_module(module), attribute)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"cannot load task {name!r}: {exc}") from None
        if not isinstance(found, TaskDefinition):
            raise ValueError(f"{name} is a {type(found).__name__}, not a TaskDefinition")
        _REGISTRY[name] = found
        return found
    raise ValueError(f"unknown task {name!r}; choose from {', '.join(task_names())}")


def task_definitions() -> tuple[TaskDefinition, ...]:
    """Every registered definition (once each)."""
    _load()
    return tuple({id(d): d for d in _REGISTRY.values()}.values())


def bench_schemas() -> dict[str, Callable[[Any], Any]]:
    """The rig file's bench sections, each with the schema that reads it, in registry order.

    Two definitions may share a section (and its schema); two schemas for
    one section are an error.

    Examples
    --------
    >>> sorted(bench_schemas())
    ['curvature', 'orientation']
    """
    schemas: dict[str, Callable[[Any], Any]] = {}
    for definition in task_definitions():
        if definition.bench is None or definition.bench_schema is None:
            continue
        known = schemas.setdefault(definition.bench, definition.bench_schema)
        if known is not definition.bench_schema:
            raise ValueError(
                f"task {definition.name!r} gives the rig section {definition.bench!r} "
                "a second schema"
            )
    return schemas


def make_task(name: str, **arguments: Any) -> Task:
    """Build task ``name`` (see :meth:`TaskDefinition.make`)."""
    return task_definition(name).make(**arguments)
