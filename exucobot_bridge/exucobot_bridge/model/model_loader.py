"""Finding and importing a user model module by bundled name, dotted name or file path."""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import sys
from pathlib import Path
from types import ModuleType

from exucobot_bridge.model.errors import ModelLoadError

BUNDLED_PACKAGE = "exucobot_bridge.bundled_models"


def bundled_model_names() -> tuple[str, ...]:
    """Names of the models shipped in ``exucobot_bridge.bundled_models`` (e.g. 'pendulum')."""
    package = importlib.import_module(BUNDLED_PACKAGE)
    return tuple(
        sorted(info.name for info in pkgutil.iter_modules(package.__path__) if not info.ispkg)
    )


def load_model_module(model: str) -> ModuleType:
    """Import the model module named by ``model`` and check it has a callable ``build``.

    ``model`` is one of:
      * a bundled model name without dots, e.g. ``"pendulum"``;
      * a dotted module name importable on ``sys.path``, e.g. ``"my_pkg.my_model"``;
      * a path to a ``.py`` file, e.g. ``"/home/me/crane.py"``.

    Raises:
        ModelLoadError: naming the model if it is not found, fails to import (the original
            exception is chained) or has no callable ``build``.
    """
    if not model or not model.strip():
        raise ModelLoadError(
            f"empty model name; choose a bundled model ({', '.join(bundled_model_names())}), "
            "a dotted module name or a .py file path"
        )
    if model.endswith(".py") or "/" in model or "\\" in model:
        module = _load_from_file(Path(model))
    else:
        module_name = model if "." in model else f"{BUNDLED_PACKAGE}.{model}"
        module = _import_by_name(model, module_name)
    build = getattr(module, "build", None)
    if not callable(build):
        raise ModelLoadError(
            f"model module '{model}' has no function build(mbs, params) -> ModelBuild"
        )
    return module


def _import_by_name(model: str, module_name: str) -> ModuleType:
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module_name.startswith(exc.name):
            hint = (
                f"; bundled models: {', '.join(bundled_model_names())}" if "." not in model else ""
            )
            raise ModelLoadError(f"model module '{model}' not found{hint}") from exc
        raise ModelLoadError(f"model module '{model}' failed to import: {exc}") from exc
    except Exception as exc:
        raise ModelLoadError(
            f"model module '{model}' failed to import: {type(exc).__name__}: {exc}"
        ) from exc


def _load_from_file(path: Path) -> ModuleType:
    if not path.is_file():
        raise ModelLoadError(f"model file '{path}' does not exist")
    module_name = f"exucobot_user_model_{path.stem}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ModelLoadError(f"model file '{path}' cannot be loaded as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        sys.modules.pop(module_name, None)
        raise ModelLoadError(
            f"model file '{path}' failed to import: {type(exc).__name__}: {exc}"
        ) from exc
    return module
