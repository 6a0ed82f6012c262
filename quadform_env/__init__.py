"""quadform_env: multi-agent formation control of nonlinear quadrotors.

Importing the package registers the environments with Gymnasium (``quadform/…`` ids) and
PettingZoo's registry without importing either (see :mod:`quadform_env.registration`), so
``import quadform_env.physics`` stays free of them.
"""

__version__ = "0.1.0"

from .registration import install as _install_registration

_install_registration()
