"""Users' optimisers by name: registered, module:Class, or an entry point."""

from importlib.metadata import EntryPoint

import numpy as np
import pytest

import activetouch.search.registry as registry
from activetouch.experiments.study import default_cases
from activetouch.search import Bounds, make_optimiser, optimiser_names, register_optimiser
from activetouch.search.snes import SNES

BOUNDS = Bounds([0.0, 0.0], [1.0, 1.0])


class Centre(SNES):
    """SNES that always recommends the centre (a stand-in for a user's method)."""

    def recommend(self):
        return self.bounds.centre


def test_a_registered_optimiser_works_by_name():
    register_optimiser("centre", Centre, popsize=4)
    try:
        assert "centre" in optimiser_names()
        opt = make_optimiser("centre", BOUNDS, rng=0)
        assert isinstance(opt, Centre) and opt.ask().shape == (4, 2)
        np.testing.assert_array_equal(opt.recommend(), [0.5, 0.5])
        with pytest.raises(ValueError, match="fixes popsize"):
            make_optimiser("centre", BOUNDS, popsize=8)
        # the benchmark study accepts it like a built-in
        assert {c.optimiser for c in default_cases(["centre"], ["paraboloid"], [0.0])} == {"centre"}
        with pytest.raises(ValueError, match="already registered"):
            register_optimiser("centre", Centre)
    finally:
        registry.unregister_optimiser("centre")
    with pytest.raises(ValueError, match="unknown optimiser 'centre'"):
        make_optimiser("centre", BOUNDS)


def test_module_class_names_and_entry_points(monkeypatch):
    assert isinstance(make_optimiser(f"{__name__}:Centre", BOUNDS, rng=0), Centre)
    with pytest.raises(ValueError, match="cannot load optimiser"):
        make_optimiser("no_such_module:X", BOUNDS)
    point = EntryPoint("centre-ep", f"{__name__}:Centre", registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "entry_points", lambda group: [point])
    monkeypatch.setattr(registry, "_entry_points_loaded", False)
    monkeypatch.setattr(registry, "_USER", {})
    assert "centre-ep" in optimiser_names()
    assert isinstance(make_optimiser("centre-ep", BOUNDS, rng=0), Centre)


def test_a_factory_must_build_an_optimiser():
    register_optimiser("nothing", lambda bounds, rng=None: object())
    try:
        with pytest.raises(TypeError, match="not an Optimiser"):
            make_optimiser("nothing", BOUNDS)
    finally:
        registry.unregister_optimiser("nothing")
