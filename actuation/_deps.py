"""Lazy import of the platform libraries behind each backend."""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import BackendUnavailableError


def require(module: str, *, extra: str, backend: str, package: str | None = None) -> ModuleType:
    """Import ``module`` or raise an error that names the pip extra providing it.

    Windows-only libraries may fail with OSError (a missing DLL) rather than
    ImportError, and some connect to a driver at import time, so any failure
    during import is reported the same way.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise BackendUnavailableError(
            f"{backend} needs the {package or module!r} package, which is not installed: "
            f"pip install 'pixeldrive[{extra}]'"
        ) from exc
    except Exception as exc:
        raise BackendUnavailableError(
            f"{backend} could not load {package or module!r} ({type(exc).__name__}: {exc}); "
            f"it is provided by pip install 'pixeldrive[{extra}]'"
        ) from exc
