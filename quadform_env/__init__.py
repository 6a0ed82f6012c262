"""quadform_env: multi-agent formation control of nonlinear quadrotors.

Importing the package registers the environments with PettingZoo's registry (where the
installed PettingZoo has one) and with Gymnasium (``quadform/…`` ids).
"""

__version__ = "0.1.0"

from . import registration as _registration

_registration.register_all()
