"""Optional dependencies: the error that names the extra to install.

Kept free of heavy imports so that the command line can catch :class:`MissingExtra` cheaply.
"""

from __future__ import annotations

import importlib


class MissingExtra(ImportError):
    """An optional dependency is not installed; the message says what to install."""


def require(module: str, purpose: str, install: str):
    """Import ``module`` or raise :class:`MissingExtra`: "<purpose> needs <module>: <install>"."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise MissingExtra(f"{purpose} needs {module}: {install}") from error
