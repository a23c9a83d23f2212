"""The error of the viewer (a light module: no meshcat import)."""

from multifinger.exceptions import MultifingerError


class ViewerError(MultifingerError):
    """The view cannot be made (missing browser, mismatched result, bad option)."""
