"""Optional dependencies: the error that names the extra to install.

Kept free of heavy imports so that the command line can catch :class:`MissingExtra` cheaply.
"""

from __future__ import annotations

import importlib


class MissingExtra(ImportError):
    """An optional dependency is not installed; the message says what to install."""


class BrokenExtra(ImportError):
    """An optional dependency is installed but fails to import (a version drift, a broken
    install); the message carries the import error itself."""


def installed(module: str) -> bool:
    """Whether the top-level package of ``module`` is installed (without importing it)."""
    import importlib.util

    try:
        return importlib.util.find_spec(module.split(".")[0]) is not None
    except (ImportError, ValueError):
        return False


def raise_missing(error: ModuleNotFoundError, modules: tuple[str, ...], purpose: str, install: str):
    """Raise for ``error``, met while importing an extra's ``modules``: :class:`MissingExtra`
    ("<purpose> needs <module>: <install>") when the module not found is one of them (or
    inside one), ``error`` itself when it is another (a broken install)."""
    name = (error.name or "").split(".")[0]
    if name in modules:
        raise MissingExtra(f"{purpose} needs {name}: {install}") from error
    raise error


def require(module: str, purpose: str, install: str):
    """Import ``module``; raise :class:`MissingExtra` ("<purpose> needs <module>: <install>")
    when it is not installed, :class:`BrokenExtra` with the real error when it is installed
    but fails to import."""
    if not installed(module):
        raise MissingExtra(f"{purpose} needs {module}: {install}")
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise BrokenExtra(
            f"{purpose} needs {module}, which is installed but fails to import: {type(error).__name__}: {error}"
        ) from error
