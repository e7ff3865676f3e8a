"""The names ``base_controller=`` accepts: a registry of controller factories.

truck_env never imports a controller package. A package registers its controllers by name,
usually when it is imported (``baselines/__init__.py`` registers every ``baselines.CONTROLLERS``
name)::

    register_controller("my_ctrl", factory)   # factory(params, dt_s, n_envs, **kwargs)

A name not registered yet is looked up in the installed plugins: the entry points of the group
:data:`ENTRY_POINT_GROUP` (``[project.entry-points."truck_env.controllers"]`` in a package's
``pyproject.toml``; this project's ``baselines = "baselines"``) are loaded, i.e. their modules
imported, which registers their names. So ``gym.make("truck_env:FireTruckAttitude-v0",
base_controller="madrc")`` works without importing ``baselines`` first.

A factory returns a plant-rate controller (architecture Contract 2) for ``n_envs`` trucks called
every ``dt_s`` [s]; ``kwargs`` are the env's ``controller_kwargs``.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

ENTRY_POINT_GROUP = "truck_env.controllers"
"""Entry-point group of the plugins that register controllers when loaded."""

ControllerFactory = Callable[..., Any]
"""``factory(params: TruckParams, dt_s: float, n_envs: int, **kwargs) -> controller``."""

_FACTORIES: dict[str, ControllerFactory] = {}
_plugins_loaded = False


def register_controller(name: str, factory: ControllerFactory) -> None:
    """Make ``name`` a valid ``base_controller``; registering a name again replaces its factory
    (a plugin re-imported, or a user's override)."""
    if not isinstance(name, str) or not name:
        raise TypeError(f"register_controller: name must be a non-empty str, got {name!r}")
    if not callable(factory):
        raise TypeError(f"register_controller({name!r}, ...): factory must be callable, got "
                        f"{factory!r}")
    _FACTORIES[name] = factory


def _load_plugins() -> None:
    """Load every entry point of :data:`ENTRY_POINT_GROUP` once (each registers on import)."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        ep.load()


def registered_controllers() -> tuple[str, ...]:
    """Every name registered so far or by an installed plugin, sorted."""
    _load_plugins()
    return tuple(sorted(_FACTORIES))


def controller_factory(name: str, parameter: str = "base_controller") -> ControllerFactory:
    """The factory registered as ``name``; ValueError naming ``parameter``, the value and the
    registered names when there is none."""
    if name not in _FACTORIES:
        _load_plugins()
    if name not in _FACTORIES:
        raise ValueError(f"{parameter} = {name!r} is not a registered controller; allowed: "
                         f"None, an object with reset/compute (Contract 2), or one of "
                         f"{registered_controllers()} (truck_env.controllers."
                         "register_controller adds names)")
    return _FACTORIES[name]


def make_controller(name: str, params: Any, dt_s: float, n_envs: int = 1,
                    parameter: str = "base_controller", **kwargs: Any) -> Any:
    """Build the controller registered as ``name`` (:func:`controller_factory`)."""
    return controller_factory(name, parameter)(params, dt_s, n_envs, **kwargs)


__all__ = ["ENTRY_POINT_GROUP", "ControllerFactory", "controller_factory", "make_controller",
           "register_controller", "registered_controllers"]
