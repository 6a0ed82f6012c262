"""quadform_env: multi-agent formation control of nonlinear quadrotors."""

__version__ = "0.1.0"
